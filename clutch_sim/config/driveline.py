"""A driveline's configuration: shafts, cone clutches, ideal gears, planetary gear sets and
torsional springs, validated as a whole.

The `driveline.*`, `shafts.<name>.*`, `clutches.<name>.*`, `gears.<name>.*`,
`planetaries.<name>.*` and `springs.<name>.*` sections of a parameter set. Each clutch
resolves to a complete single-clutch parameter set: the top-level sections with the clutch's
own values on top, so a file lists only what differs. Any clutch, gear, planetary member or
spring end may name `ground`, the housing, in place of a shaft.
"""

import dataclasses
import difflib
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from clutch_sim.config.schema import (
    AT_START,
    BOOL,
    FLOAT,
    PARAMETERS,
    PARAMETERS_BY_NAME,
    ParamSpec,
)
from clutch_sim.config.speed_constraints import (
    CONSISTENCY_TOLERANCE,
    GROUND,
    clutch_row,
    fixed_ratio,
    forced_to_rest,
    gear_row,
    holds,
    planetary_row,
)
from clutch_sim.config.values import ParameterError, check_range, coerce

DRIVELINE_SECTIONS = ("driveline", "shafts", "clutches", "gears", "planetaries", "springs")
_LISTS = {"shafts": "shaft", "clutches": "clutch", "gears": "gear",
          "planetaries": "planetary", "springs": "spring"}
# The single-clutch plant's parameters that the driveline sections replace (a driveline's
# joints are its shafts and clutches, by name; joints.effort_command_joints and
# joints.publish_actuator still apply).
REPLACED_SECTIONS = ("plant",)
REPLACED_PARAMETERS = ("initial.base_speed", "initial.follower_speed", "joints.base_name",
                       "joints.follower_name", "joints.actuator_name")
# What each clutch takes from the top level unless it sets its own value.
CLUTCH_SECTIONS = ("geometry", "friction", "thermal", "shift_linkage", "faults", "actuator")
CLUTCH_PARAMETERS = tuple(spec.name for spec in PARAMETERS
                          if spec.section in CLUTCH_SECTIONS or spec.name == "initial.locked")
# A shaft's fields, each checked like the single-clutch parameter it generalises, and its
# speed-squared load.
SHAFT_FIELDS = {"inertia": PARAMETERS_BY_NAME["plant.base_inertia"],
                "damping": PARAMETERS_BY_NAME["plant.base_damping"],
                "torque": PARAMETERS_BY_NAME["plant.drive_torque"],
                "initial_speed": PARAMETERS_BY_NAME["initial.base_speed"],
                "quadratic_drag": ParamSpec("quadratic_drag", FLOAT, 0.0, "N*m*s^2/rad^2",
                                            "load torque -q w |w|", minimum=0.0,
                                            maximum=1e3)}
SHAFT_LIMITS = {"torque": "limits.max_torque", "initial_speed": "limits.max_speed"}
ONE_WAY = ParamSpec("one_way", BOOL, False, "", "a freewheel in parallel: the slip never "
                    "goes negative", applies=AT_START)
GEAR_RATIO = ParamSpec("ratio", FLOAT, None, "1",
                       "base speed / follower speed; negative reverses", minimum=-1e3,
                       maximum=1e3, applies=AT_START)
MIN_GEAR_RATIO = 1e-3  # |ratio| below this is no plausible gear stage
PLANETARY_MEMBERS = ("sun", "ring", "carrier")
PLANETARY_RATIO = ParamSpec("ratio", FLOAT, None, "1", "ring teeth / sun teeth",
                            minimum=1.0, minimum_exclusive=True, maximum=1e3,
                            applies=AT_START)
SPRING_FIELDS = {
    "stiffness": ParamSpec("stiffness", FLOAT, None, "N*m/rad", "torsional stiffness",
                           minimum=0.0, minimum_exclusive=True, maximum=1e9),
    "damping": ParamSpec("damping", FLOAT, 0.0, "N*m*s/rad", "torsional damping",
                         minimum=0.0, maximum=1e6),
    "initial_twist": ParamSpec("initial_twist", FLOAT, 0.0, "rad", "twist at the start",
                               minimum=-1e3, maximum=1e3, applies=AT_START)}
# The fixed-at-start fields of each section besides the driveline's lists.
_GRAPH_FIELDS = {"clutches": ("base", "follower", ONE_WAY.name),
                 "gears": ("base", "follower", "ratio"),
                 "planetaries": (*PLANETARY_MEMBERS, "ratio"),
                 "springs": ("base", "follower", "initial_twist")}
_GRAPH_DEFAULTS = {ONE_WAY.name: ONE_WAY.default,
                   "initial_twist": SPRING_FIELDS["initial_twist"].default}
# The fastest spring mode the step integrates faithfully has this many steps per period.
STEPS_PER_SPRING_PERIOD = 20
# A ROS name token: it becomes part of topic and joint names.
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NOT_SET = "(not set)"


@dataclass(frozen=True)
class Shaft:
    name: str
    inertia_kg_m2: float
    damping_nm_s_rad: float
    torque_nm: float  # default applied torque, positive along positive rotation
    initial_speed_rad_s: float
    quadratic_drag_nm_s2_rad2: float = 0.0  # load torque -q w |w|


# Every element's `base`, `follower` or planetary member is a shaft's name or GROUND.

@dataclass(frozen=True)
class Clutch:
    name: str
    base: str
    follower: str
    params: Mapping[str, object]  # the complete single-clutch parameter set it resolves to
    overrides: dict[str, object]  # its own values, by top-level name
    one_way: bool = False  # a freewheel in parallel: the slip wF - wB never goes negative

    @property
    def members(self) -> tuple[str, str]:
        return self.base, self.follower


@dataclass(frozen=True)
class Gear:
    name: str
    base: str
    follower: str
    ratio: float  # base speed = ratio x follower speed

    @property
    def members(self) -> tuple[str, str]:
        return self.base, self.follower


@dataclass(frozen=True)
class Planetary:
    """w_sun + ratio w_ring = (1 + ratio) w_carrier."""

    name: str
    sun: str
    ring: str
    carrier: str
    ratio: float  # ring teeth / sun teeth, > 1

    @property
    def members(self) -> tuple[str, str, str]:
        return self.sun, self.ring, self.carrier


@dataclass(frozen=True)
class Spring:
    """Twist phi_follower - phi_base + initial_twist; torque on the follower
    -(stiffness twist + damping twist rate), the opposite on the base."""

    name: str
    base: str
    follower: str
    stiffness_nm_rad: float
    damping_nm_s_rad: float
    initial_twist_rad: float

    @property
    def members(self) -> tuple[str, str]:
        return self.base, self.follower


@dataclass(frozen=True)
class Driveline:
    """Shafts, clutches, gears, planetaries and springs in the order listed (the order of the
    outputs)."""

    shafts: tuple[Shaft, ...]
    clutches: tuple[Clutch, ...]
    gears: tuple[Gear, ...]
    planetaries: tuple[Planetary, ...] = ()
    springs: tuple[Spring, ...] = ()

    def resolved_clutch_values(self) -> dict[str, dict[str, object]]:
        """Each clutch's resolved section values (top level plus its own), for recording."""
        return {clutch.name: {name: _plain(clutch.params[name]) for name in CLUTCH_PARAMETERS}
                for clutch in self.clutches}

    @property
    def needs_general_solver(self) -> bool:
        """Whether an element needs the general constraint basis (the model's
        TransmissionPlant) rather than rigid groups of one speed: a planetary, a spring, a
        brake or a gear to ground, a one-way clutch, a quadratic drag."""
        return bool(self.planetaries or self.springs
                    or any(c.one_way for c in self.clutches)
                    or any(GROUND in (e.base, e.follower) for e in (*self.clutches, *self.gears))
                    or any(s.quadratic_drag_nm_s2_rad2 for s in self.shafts))


def _plain(value: object) -> object:
    return list(value) if isinstance(value, tuple) else value


def clutch_prefixes(params) -> list[tuple[str, Mapping[str, object]]]:
    """(prefix, parameters) of every clutch of a validated parameter set, as listed: '' and
    the set itself for the single clutch, `<name>/` and its resolved set for a driveline's
    (the prefix of its commands and signals)."""
    driveline = params.driveline
    if driveline is None:
        return [("", params)]
    return [(f"{clutch.name}/", clutch.params) for clutch in driveline.clutches]


def is_driveline_name(name: str) -> bool:
    return name.split(".", 1)[0] in DRIVELINE_SECTIONS


def is_graph_name(name: str) -> bool:
    """Whether the name shapes the graph (fixed at start): the lists, what an element joins,
    the ratios, a clutch's one_way, a spring's initial_twist."""
    section, _, rest = name.partition(".")
    field = rest.partition(".")[2]
    return section == "driveline" or field in _GRAPH_FIELDS.get(section, ())


def graph_value(values: Mapping[str, object], name: str) -> object:
    """The value of a graph name in dotted `values`: as given, else its default (None for
    one that has none)."""
    return values.get(name, _GRAPH_DEFAULTS.get(name.rpartition(".")[2]))


def is_replaced_name(name: str) -> bool:
    return name.split(".", 1)[0] in REPLACED_SECTIONS or name in REPLACED_PARAMETERS


def resolve_driveline(values: Mapping[str, object], top: Mapping[str, object],
                      given_top: Mapping[str, object],
                      validate_clutch: Callable[[dict], Mapping[str, object]]) -> Driveline:
    """Check the driveline sections in `values` (dotted names) against the validated
    top-level parameters `top` (`given_top`: those the file set) and build the Driveline.
    `validate_clutch` validates one clutch's single-clutch values. Raises ParameterError."""
    for name, value in values.items():
        if name.startswith("driveline.") and name[len("driveline."):] not in _LISTS:
            raise ParameterError(name, value, "unknown parameter (driveline takes "
                                              + ", ".join(_LISTS) + ")")
    names = {section: _name_list(values, section) for section in _LISTS}
    if not names["shafts"]:
        raise ParameterError("driveline.shafts", values.get("driveline.shafts", []),
                             "must list at least one shaft")
    _check_unique(names)
    fields = _fields_by_element(values, names)
    listed = names["shafts"]
    shafts = tuple(_shaft(name, fields["shafts"][name], top) for name in listed)
    clutches = tuple(
        _clutch(name, fields["clutches"][name], listed, given_top, validate_clutch)
        for name in names["clutches"])
    gears = tuple(_gear(name, fields["gears"][name], listed) for name in names["gears"])
    planetaries = tuple(_planetary(name, fields["planetaries"][name], listed)
                        for name in names["planetaries"])
    springs = tuple(_spring(name, fields["springs"][name], listed)
                    for name in names["springs"])
    driveline = Driveline(shafts, clutches, gears, planetaries, springs)
    _check_every_shaft_joined(driveline)
    _check_consistent_constraints(driveline)
    _check_initial_speeds(driveline)
    _check_one_way_slips(driveline)
    _check_spring_frequency(driveline, top["sim.step_rate"])
    return driveline


def _name_list(values: Mapping[str, object], section: str) -> list[str]:
    key = f"driveline.{section}"
    listed = values.get(key, [])
    if not isinstance(listed, (list, tuple)) or not all(isinstance(n, str) for n in listed):
        raise ParameterError(key, listed, f"must be a list of {_LISTS[section]} names")
    for name in listed:
        if not _NAME_TOKEN.fullmatch(name) or "__" in name:
            raise ParameterError(key, listed, f"'{name}' is not a valid ROS name token "
                                              "(letters, digits and single underscores, not "
                                              "starting with a digit)")
        if name == GROUND:
            raise ParameterError(key, listed, f"'{GROUND}' is reserved for the housing, which "
                                              "any element may name without listing it")
    return list(listed)


def _check_unique(names: dict[str, list[str]]) -> None:
    seen: dict[str, str] = {}
    for section, listed in names.items():
        for name in listed:
            if name in seen:
                raise ParameterError(f"driveline.{section}", listed,
                                     f"'{name}' is already the name of a {seen[name]}: names "
                                     "are unique across shafts, clutches, gears, planetaries "
                                     "and springs")
            seen[name] = _LISTS[section]


def _fields_by_element(values: Mapping[str, object],
                       names: dict[str, list[str]]) -> dict[str, dict[str, dict]]:
    """{'shafts': {'engine': {'inertia': 0.2, ...}}, ...}; a section of an unlisted name is
    refused, and so is a listed name without a section."""
    fields: dict[str, dict[str, dict]] = {s: {n: {} for n in names[s]} for s in _LISTS}
    for key, value in values.items():
        section, _, rest = key.partition(".")
        if section not in _LISTS:
            continue
        element, _, field = rest.partition(".")
        if not element:
            raise ParameterError(key, value, f"must be a mapping of {_LISTS[section]} sections "
                                             f"(the names are listed in driveline.{section})")
        if not field and element in fields[section]:
            raise ParameterError(key, value, f"must be a mapping of the {_LISTS[section]}'s "
                                             "parameters")
        if element not in fields[section]:
            raise ParameterError(key, value, f"'{element}' is not listed in driveline.{section}")
        fields[section][element][field] = value
    for section, elements in fields.items():
        for name, element_fields in elements.items():
            if not element_fields:
                raise ParameterError(f"driveline.{section}", names[section],
                                     f"{_LISTS[section]} '{name}' has no section "
                                     f"'{section}.{name}'")
    return fields


def _unknown_field(prefix: str, field: str, value: object, allowed: list[str]) -> ParameterError:
    close = difflib.get_close_matches(field, allowed, n=1)
    hint = f" (did you mean '{prefix}.{close[0]}'?)" if close else ""
    return ParameterError(f"{prefix}.{field}", value, f"unknown parameter{hint}")


def _checked(spec: ParamSpec, name: str, value: object) -> object:
    named = dataclasses.replace(spec, name=name)
    value = coerce(named, value)
    check_range(named, value)
    return value


def _shaft(name: str, fields: dict, top: Mapping[str, object]) -> Shaft:
    checked = {}
    for field, value in fields.items():
        key = f"shafts.{name}.{field}"
        if field not in SHAFT_FIELDS:
            raise _unknown_field(f"shafts.{name}", field, value, list(SHAFT_FIELDS))
        checked[field] = _checked(SHAFT_FIELDS[field], key, value)
        limit_name = SHAFT_LIMITS.get(field)
        if limit_name and abs(checked[field]) > top[limit_name]:
            raise ParameterError(key, value, f"must be within {limit_name} "
                                             f"({top[limit_name]:g})")
    if "inertia" not in checked:
        raise ParameterError(f"shafts.{name}.inertia", _NOT_SET,
                             "every shaft needs its inertia (kg*m^2)")
    return Shaft(name, checked["inertia"], checked.get("damping", 0.0),
                 checked.get("torque", 0.0), checked.get("initial_speed", 0.0),
                 checked.get("quadratic_drag", 0.0))


def _shaft_or_ground(key: str, fields: dict, field: str, shafts: list[str]) -> str:
    shaft = fields.get(field, _NOT_SET)
    if shaft != GROUND and shaft not in shafts:
        raise ParameterError(key, shaft, "must name a shaft of driveline.shafts ("
                             + ", ".join(shafts) + f") or {GROUND}")
    return shaft


def _joined_shafts(kind: str, name: str, fields: dict, shafts: list[str]) -> tuple[str, str]:
    base, follower = (_shaft_or_ground(f"{kind}.{name}.{end}", fields, end, shafts)
                      for end in ("base", "follower"))
    if base == follower:
        what = GROUND if base == GROUND else f"shaft '{base}'"
        raise ParameterError(f"{kind}.{name}.follower", follower,
                             f"joins {what} to itself: base and follower must differ")
    return base, follower


def _clutch(name: str, fields: dict, shafts: list[str], given_top: Mapping[str, object],
            validate_clutch: Callable[[dict], Mapping[str, object]]) -> Clutch:
    overrides = {}
    for field, value in fields.items():
        if field in ("base", "follower", ONE_WAY.name):
            continue
        if field not in CLUTCH_PARAMETERS:
            raise _unknown_field(f"clutches.{name}", field, value,
                                 ["base", "follower", ONE_WAY.name, *CLUTCH_PARAMETERS])
        overrides[field] = value
    base, follower = _joined_shafts("clutches", name, fields, shafts)
    one_way = _checked(ONE_WAY, f"clutches.{name}.{ONE_WAY.name}",
                       fields.get(ONE_WAY.name, ONE_WAY.default))
    try:
        params = validate_clutch({**given_top, **overrides})
    except ParameterError as error:
        if error.name in overrides:  # the clutch's own value: name it as written
            raise ParameterError(f"clutches.{name}.{error.name}", error.value,
                                 error.rule) from None
        raise ParameterError(error.name, error.value,
                             f"{error.rule} (in clutch '{name}')") from None
    return Clutch(name, base, follower, params, overrides, one_way)


def _gear(name: str, fields: dict, shafts: list[str]) -> Gear:
    for field, value in fields.items():
        if field not in ("base", "follower", "ratio"):
            raise _unknown_field(f"gears.{name}", field, value, ["base", "follower", "ratio"])
    base, follower = _joined_shafts("gears", name, fields, shafts)
    key = f"gears.{name}.ratio"
    if "ratio" not in fields:
        raise ParameterError(key, _NOT_SET, "every gear needs its ratio (base speed / "
                                            "follower speed)")
    ratio = _checked(GEAR_RATIO, key, fields["ratio"])
    if abs(ratio) < MIN_GEAR_RATIO:
        raise ParameterError(key, ratio, f"|ratio| must be at least {MIN_GEAR_RATIO:g} (a "
                                         "gear is a rigid, non-zero ratio)")
    return Gear(name, base, follower, ratio)


def _planetary(name: str, fields: dict, shafts: list[str]) -> Planetary:
    for field, value in fields.items():
        if field not in (*PLANETARY_MEMBERS, "ratio"):
            raise _unknown_field(f"planetaries.{name}", field, value,
                                 [*PLANETARY_MEMBERS, "ratio"])
    members: list[str] = []
    for member in PLANETARY_MEMBERS:
        key = f"planetaries.{name}.{member}"
        shaft = _shaft_or_ground(key, fields, member, shafts)
        if shaft in members:
            raise ParameterError(key, shaft, f"is already the planetary's "
                                             f"{PLANETARY_MEMBERS[members.index(shaft)]}: sun, "
                                             "ring and carrier must be three different shafts "
                                             f"(or two and {GROUND})")
        members.append(shaft)
    key = f"planetaries.{name}.ratio"
    if "ratio" not in fields:
        raise ParameterError(key, _NOT_SET, "every planetary needs its ratio (ring teeth / "
                                            "sun teeth)")
    return Planetary(name, *members, _checked(PLANETARY_RATIO, key, fields["ratio"]))


def _spring(name: str, fields: dict, shafts: list[str]) -> Spring:
    for field, value in fields.items():
        if field not in ("base", "follower", *SPRING_FIELDS):
            raise _unknown_field(f"springs.{name}", field, value,
                                 ["base", "follower", *SPRING_FIELDS])
    base, follower = _joined_shafts("springs", name, fields, shafts)
    if "stiffness" not in fields:
        raise ParameterError(f"springs.{name}.stiffness", _NOT_SET,
                             "every spring needs its stiffness (N*m/rad)")
    stiffness, damping, initial_twist = (
        _checked(spec, f"springs.{name}.{field}", fields.get(field, spec.default))
        for field, spec in SPRING_FIELDS.items())
    return Spring(name, base, follower, stiffness, damping, initial_twist)


def _check_every_shaft_joined(driveline: Driveline) -> None:
    joined = {member for element in _elements(driveline) for member in element.members}
    for shaft in driveline.shafts:
        if shaft.name not in joined:
            raise ParameterError(f"shafts.{shaft.name}", shaft.name,
                                 "is joined to nothing: no clutch, gear, planetary or spring "
                                 "names it")


def _elements(driveline: Driveline) -> Iterator:
    yield from (*driveline.clutches, *driveline.gears, *driveline.planetaries,
                *driveline.springs)


def close_ratios(a: float, b: float) -> bool:
    return abs(a - b) <= CONSISTENCY_TOLERANCE * max(abs(a), abs(b))


def _rigid_stages(driveline: Driveline) -> tuple[list, list]:
    """(element, its speed constraint row): the gears then the planetaries, for good; then
    the clutches that start locked (they may open). Each kind in name order."""
    def by_name(element):
        return element.name

    permanent = [(gear, gear_row(gear)) for gear in sorted(driveline.gears, key=by_name)]
    permanent += [(planetary, planetary_row(planetary))
                  for planetary in sorted(driveline.planetaries, key=by_name)]
    locked = [(clutch, clutch_row(clutch)) for clutch in sorted(driveline.clutches, key=by_name)
              if clutch.params["initial.locked"]]
    return permanent, locked


def _check_consistent_constraints(driveline: Driveline) -> None:
    """Each rigid element in turn must not hold a shaft at rest that nothing joins to ground:
    that contradicts the elements before it (a loop whose ratios disagree). A shaft at rest
    is fine where ground holds it: through the gears and planetaries for theirs (a clutch
    may open), through those and the locked clutches for a clutch's. Rows that repeat what
    others fix are fine."""
    shafts = [shaft.name for shaft in driveline.shafts]
    rows: list[dict[str, float]] = []
    before: list = []
    for stage in _rigid_stages(driveline):
        grounded = _joined_to_ground([*before, *(element for element, _ in stage)])
        for element, row in stage:
            stopped = [shaft for shaft in forced_to_rest([*rows, row], shafts)
                       if shaft not in grounded]
            if stopped:
                raise _contradiction(element, rows, shafts, stopped)
            rows.append(row)
            before.append(element)


def _joined_to_ground(elements: list) -> set[str]:
    """The shafts the elements join to ground, directly or through one another."""
    reached, grown = {GROUND}, True
    while grown:
        grown = False
        for element in elements:
            if reached.intersection(element.members) and not reached.issuperset(
                    element.members):
                reached.update(element.members)
                grown = True
    return reached


def _contradiction(element, rows: list[dict[str, float]], shafts: list[str],
                   stopped: list[str]) -> ParameterError:
    """The refusal of the rigid element that, with `rows` before it, holds `stopped` at
    rest: what the rows before fix of its ends' speeds when they fix it, else what it
    stops."""
    stops = f"it holds {', '.join(stopped)} at rest, and nothing joins them to ground"
    if isinstance(element, Planetary):
        return ParameterError(f"planetaries.{element.name}.ratio", element.ratio,
                              f"contradicts the gears and planetaries before it: {stops}")
    fixed = fixed_ratio(rows, shafts, element.base, element.follower)
    fixes = None if fixed is None else f"{element.base} / {element.follower} at {fixed:.12g}"
    if isinstance(element, Gear):
        return ParameterError(f"gears.{element.name}.ratio", element.ratio,
                              "closes a rigid loop of gears whose ratios disagree: "
                              + (f"the other gears fix {fixes}" if fixes else stops))
    own = "initial.locked" in element.overrides
    return ParameterError(
        f"clutches.{element.name}.initial.locked" if own else "initial.locked", True,
        f"clutch '{element.name}' cannot start locked: "
        + (f"the gears, planetaries and the clutches locked with it fix {fixes}, not 1"
           if fixes else stops))


def _initial_speeds(driveline: Driveline) -> dict[str, float]:
    """Every shaft's initial speed by name, and ground's."""
    return {GROUND: 0.0,
            **{shaft.name: shaft.initial_speed_rad_s for shaft in driveline.shafts}}


def _speeds_text(shafts: tuple[str, ...], speed: dict[str, float],
                 roles: tuple[str, ...] = ()) -> str:
    """'input 10.0 rad/s, ...', or with roles 'input (sun) 10.0 rad/s, ...'."""
    labels = ([f"{shaft} ({role})" for shaft, role in zip(shafts, roles, strict=True)]
              if roles else shafts)
    return ", ".join(f"{label} {speed[shaft]!r} rad/s"
                     for label, shaft in zip(labels, shafts, strict=True))


def _check_initial_speeds(driveline: Driveline) -> None:
    """The initial speeds satisfy every gear, planetary and starting-locked clutch."""
    speed = _initial_speeds(driveline)
    for gear in driveline.gears:
        if not holds(gear_row(gear), speed):
            raise ParameterError(f"gears.{gear.name}.ratio", gear.ratio,
                                 "initial speeds disagree with it: "
                                 + _speeds_text(gear.members, speed))
    for planetary in driveline.planetaries:
        if not holds(planetary_row(planetary), speed):
            raise ParameterError(f"planetaries.{planetary.name}.ratio", planetary.ratio,
                                 "initial speeds disagree with w_sun + ratio w_ring = (1 + "
                                 "ratio) w_carrier: "
                                 + _speeds_text(planetary.members, speed, PLANETARY_MEMBERS))
    for clutch in driveline.clutches:
        if clutch.params["initial.locked"] and not holds(clutch_row(clutch), speed):
            raise _unequal_locked_speeds(clutch, speed)


def _unequal_locked_speeds(clutch: Clutch, speed: dict[str, float]) -> ParameterError:
    if GROUND in clutch.members:
        shaft = clutch.base if clutch.follower == GROUND else clutch.follower
        return ParameterError(f"shafts.{shaft}.initial_speed", speed[shaft],
                              f"must be 0 when brake '{clutch.name}' starts locked (ground "
                              "does not turn)")
    return ParameterError(f"shafts.{clutch.follower}.initial_speed", speed[clutch.follower],
                          f"must equal shafts.{clutch.base}.initial_speed "
                          f"({speed[clutch.base]:g}) when clutch '{clutch.name}' starts locked")


def _check_one_way_slips(driveline: Driveline) -> None:
    speed = _initial_speeds(driveline)
    for clutch in driveline.clutches:
        follower, base = speed[clutch.follower], speed[clutch.base]
        if clutch.one_way and follower - base < -CONSISTENCY_TOLERANCE * max(abs(follower),
                                                                              abs(base)):
            raise ParameterError(
                f"clutches.{clutch.name}.{ONE_WAY.name}", True,
                f"a freewheel's slip (follower - base speed) never goes negative, and it "
                f"starts at {follower - base:g} rad/s: {clutch.follower} {follower!r} rad/s, "
                f"{clutch.base} {base!r} rad/s")


def _spring_modes(driveline: Driveline):
    """(eigenvalues, modes) of M^-1 K over the shafts, ascending: M the shafts' inertias, K the
    springs' stiffness (rigid constraints left out: they only lower the top frequency). The
    modes are the columns, as shaft angles."""
    import numpy as np

    index = {shaft.name: i for i, shaft in enumerate(driveline.shafts)}
    stiffness = np.zeros((len(index), len(index)))
    for spring in driveline.springs:
        twist = _twist_vector(spring, index)
        stiffness += spring.stiffness_nm_rad * np.outer(twist, twist)
    scale = 1.0 / np.sqrt([shaft.inertia_kg_m2 for shaft in driveline.shafts])
    # M^-1/2 K M^-1/2 is symmetric with the same eigenvalues; modes = M^-1/2 its vectors.
    eigenvalues, vectors = np.linalg.eigh(stiffness * np.outer(scale, scale))
    return eigenvalues, scale[:, None] * vectors


def _twist_vector(spring: Spring, index: dict[str, int]):
    """b with twist rate = b . shaft speeds (ground's term left out)."""
    import numpy as np

    twist = np.zeros(len(index))
    for end, sign in ((spring.follower, 1.0), (spring.base, -1.0)):
        if end != GROUND:
            twist[index[end]] += sign
    return twist


def highest_spring_frequency_hz(driveline: Driveline) -> float:
    """sqrt(lambda_max(M^-1 K)) / (2 pi), 0 without springs."""
    if not driveline.springs:
        return 0.0
    eigenvalues, _ = _spring_modes(driveline)
    return math.sqrt(max(float(eigenvalues[-1]), 0.0)) / (2.0 * math.pi)


def _check_spring_frequency(driveline: Driveline, step_rate_hz: float) -> None:
    """The fastest spring mode is at most sim.step_rate / 20: refused by the spring that
    carries most of that mode's energy."""
    frequency_hz = highest_spring_frequency_hz(driveline)
    limit_hz = step_rate_hz / STEPS_PER_SPRING_PERIOD
    if frequency_hz <= limit_hz:
        return
    _, modes = _spring_modes(driveline)
    index = {shaft.name: i for i, shaft in enumerate(driveline.shafts)}
    top = modes[:, -1]
    spring = max(driveline.springs, key=lambda s: s.stiffness_nm_rad
                 * float(_twist_vector(s, index) @ top) ** 2)
    raise ParameterError(
        f"springs.{spring.name}.stiffness", spring.stiffness_nm_rad,
        f"the spring network's highest natural frequency is {frequency_hz:.4g} Hz, more than "
        f"sim.step_rate / {STEPS_PER_SPRING_PERIOD} ({limit_hz:g} Hz); it needs "
        f"sim.step_rate >= {math.ceil(STEPS_PER_SPRING_PERIOD * frequency_hz)}")
