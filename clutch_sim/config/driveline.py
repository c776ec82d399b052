"""A driveline's configuration: shafts, cone clutches and ideal gears, validated as a whole.

The `driveline.*`, `shafts.<name>.*`, `clutches.<name>.*` and `gears.<name>.*` sections of a
parameter set. Each clutch resolves to a complete single-clutch parameter set: the top-level
sections with the clutch's own values on top, so a file lists only what differs.
"""

import dataclasses
import difflib
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from clutch_sim.config.schema import FLOAT, PARAMETERS, PARAMETERS_BY_NAME, ParamSpec
from clutch_sim.config.values import ParameterError, check_range, coerce

DRIVELINE_SECTIONS = ("driveline", "shafts", "clutches", "gears")
_LISTS = {"shafts": "shaft", "clutches": "clutch", "gears": "gear"}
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
# A shaft's fields, each checked like the single-clutch parameter it generalises.
SHAFT_FIELDS = {"inertia": "plant.base_inertia", "damping": "plant.base_damping",
                "torque": "plant.drive_torque", "initial_speed": "initial.base_speed"}
SHAFT_LIMITS = {"torque": "limits.max_torque", "initial_speed": "limits.max_speed"}
GEAR_RATIO = ParamSpec("ratio", FLOAT, None, "1",
                       "base speed / follower speed; negative reverses", minimum=-1e3,
                       maximum=1e3)
MIN_GEAR_RATIO = 1e-3  # |ratio| below this is no plausible gear stage
RATIO_TOLERANCE = 1e-9  # relative: products of float ratios are rarely exactly equal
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


@dataclass(frozen=True)
class Clutch:
    name: str
    base: str
    follower: str
    params: Mapping[str, object]  # the complete single-clutch parameter set it resolves to
    overrides: dict[str, object]  # its own values, by top-level name


@dataclass(frozen=True)
class Gear:
    name: str
    base: str
    follower: str
    ratio: float  # base speed = ratio x follower speed


@dataclass(frozen=True)
class Driveline:
    """Shafts, clutches and gears in the order listed (the order of the outputs)."""

    shafts: tuple[Shaft, ...]
    clutches: tuple[Clutch, ...]
    gears: tuple[Gear, ...]

    def resolved_clutch_values(self) -> dict[str, dict[str, object]]:
        """Each clutch's resolved section values (top level plus its own), for recording."""
        return {clutch.name: {name: _plain(clutch.params[name]) for name in CLUTCH_PARAMETERS}
                for clutch in self.clutches}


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
    """Whether the name shapes the graph (fixed at start): the lists, what a clutch or gear
    joins, a gear's ratio."""
    section, _, rest = name.partition(".")
    field = rest.partition(".")[2]
    return (section == "driveline"
            or (section in ("clutches", "gears") and field in ("base", "follower"))
            or (section == "gears" and field == "ratio"))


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
            raise ParameterError(name, value, "unknown parameter (driveline takes shafts, "
                                              "clutches, gears)")
    names = {section: _name_list(values, section) for section in _LISTS}
    if not names["shafts"]:
        raise ParameterError("driveline.shafts", values.get("driveline.shafts", []),
                             "must list at least one shaft")
    _check_unique(names)
    fields = _fields_by_element(values, names)
    shafts = tuple(_shaft(name, fields["shafts"][name], top) for name in names["shafts"])
    clutches = tuple(
        _clutch(name, fields["clutches"][name], names["shafts"], given_top, validate_clutch)
        for name in names["clutches"])
    gears = tuple(_gear(name, fields["gears"][name], names["shafts"])
                  for name in names["gears"])
    driveline = Driveline(shafts, clutches, gears)
    _check_every_shaft_joined(driveline)
    _check_rigid_loops(driveline)
    _check_initial_speeds(driveline)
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
    return list(listed)


def _check_unique(names: dict[str, list[str]]) -> None:
    seen: dict[str, str] = {}
    for section, listed in names.items():
        for name in listed:
            if name in seen:
                raise ParameterError(f"driveline.{section}", listed,
                                     f"'{name}' is already the name of a {seen[name]}: names "
                                     "are unique across shafts, clutches and gears")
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
        checked[field] = _checked(PARAMETERS_BY_NAME[SHAFT_FIELDS[field]], key, value)
        limit_name = SHAFT_LIMITS.get(field)
        if limit_name and abs(checked[field]) > top[limit_name]:
            raise ParameterError(key, value, f"must be within {limit_name} "
                                             f"({top[limit_name]:g})")
    if "inertia" not in checked:
        raise ParameterError(f"shafts.{name}.inertia", _NOT_SET,
                             "every shaft needs its inertia (kg*m^2)")
    return Shaft(name, checked["inertia"], checked.get("damping", 0.0),
                 checked.get("torque", 0.0), checked.get("initial_speed", 0.0))


def _joined_shafts(kind: str, name: str, fields: dict, shafts: list[str]) -> tuple[str, str]:
    ends = []
    for end in ("base", "follower"):
        key = f"{kind}.{name}.{end}"
        shaft = fields.get(end, _NOT_SET)
        if shaft not in shafts:
            raise ParameterError(key, shaft, "must name a shaft of driveline.shafts ("
                                 + ", ".join(shafts) + ")")
        ends.append(shaft)
    if ends[0] == ends[1]:
        raise ParameterError(f"{kind}.{name}.follower", ends[1],
                             f"joins shaft '{ends[0]}' to itself: base and follower must "
                             "differ")
    return ends[0], ends[1]


def _clutch(name: str, fields: dict, shafts: list[str], given_top: Mapping[str, object],
            validate_clutch: Callable[[dict], Mapping[str, object]]) -> Clutch:
    overrides = {}
    for field, value in fields.items():
        if field in ("base", "follower"):
            continue
        if field not in CLUTCH_PARAMETERS:
            raise _unknown_field(f"clutches.{name}", field, value,
                                 ["base", "follower", *CLUTCH_PARAMETERS])
        overrides[field] = value
    base, follower = _joined_shafts("clutches", name, fields, shafts)
    try:
        params = validate_clutch({**given_top, **overrides})
    except ParameterError as error:
        if error.name in overrides:  # the clutch's own value: name it as written
            raise ParameterError(f"clutches.{name}.{error.name}", error.value,
                                 error.rule) from None
        raise ParameterError(error.name, error.value,
                             f"{error.rule} (in clutch '{name}')") from None
    return Clutch(name, base, follower, params, overrides)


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


def _check_every_shaft_joined(driveline: Driveline) -> None:
    joined = {end for element in (*driveline.clutches, *driveline.gears)
              for end in (element.base, element.follower)}
    for shaft in driveline.shafts:
        if shaft.name not in joined:
            raise ParameterError(f"shafts.{shaft.name}", shaft.name,
                                 "is joined to nothing: no clutch or gear names it as base "
                                 "or follower")


def close_ratios(a: float, b: float) -> bool:
    return abs(a - b) <= RATIO_TOLERANCE * max(abs(a), abs(b))


class _RatioForest:
    """Shafts in rigid sets with each shaft's speed as a factor times its set's root speed."""

    def __init__(self, shafts: list[str]):
        self.root = {name: name for name in shafts}
        self.factor = {name: 1.0 for name in shafts}

    def find(self, shaft: str) -> tuple[str, float]:
        factor = 1.0
        while self.root[shaft] != shaft:
            factor *= self.factor[shaft]
            shaft = self.root[shaft]
        return shaft, factor

    def join(self, base: str, follower: str, ratio: float) -> float | None:
        """Join with w_base = ratio w_follower; returns None, or when both are already in one
        set the ratio w_base / w_follower that set fixes."""
        base_root, base_factor = self.find(base)
        follower_root, follower_factor = self.find(follower)
        if base_root == follower_root:
            return base_factor / follower_factor
        # w_follower_root = (base_factor / (ratio follower_factor)) w_base_root
        self.root[follower_root] = base_root
        self.factor[follower_root] = base_factor / (ratio * follower_factor)
        return None


def _check_rigid_loops(driveline: Driveline) -> None:
    """Gears, then clutches that start locked, in name order: each that closes a loop must
    agree with the ratio the loop already fixes."""
    forest = _RatioForest([shaft.name for shaft in driveline.shafts])
    for gear in sorted(driveline.gears, key=lambda g: g.name):
        fixed = forest.join(gear.base, gear.follower, gear.ratio)
        if fixed is not None and not close_ratios(fixed, gear.ratio):
            raise ParameterError(f"gears.{gear.name}.ratio", gear.ratio,
                                 f"closes a rigid loop of gears whose ratios disagree: the "
                                 f"other gears fix {gear.base} / {gear.follower} at {fixed:.12g}")
    for clutch in sorted(driveline.clutches, key=lambda c: c.name):
        if not clutch.params["initial.locked"]:
            continue
        fixed = forest.join(clutch.base, clutch.follower, 1.0)
        if fixed is not None and not close_ratios(fixed, 1.0):
            own = "initial.locked" in clutch.overrides
            raise ParameterError(
                f"clutches.{clutch.name}.initial.locked" if own else "initial.locked", True,
                f"clutch '{clutch.name}' cannot start locked: the gears and the clutches "
                f"locked with it fix {clutch.base} / {clutch.follower} at {fixed:.12g}, not 1")


def _check_initial_speeds(driveline: Driveline) -> None:
    speed = {shaft.name: shaft.initial_speed_rad_s for shaft in driveline.shafts}
    for gear in driveline.gears:
        geared = gear.ratio * speed[gear.follower]
        if not close_ratios(speed[gear.base], geared):
            raise ParameterError(f"gears.{gear.name}.ratio", gear.ratio,
                                 f"initial speeds disagree with it: {gear.base} "
                                 f"{speed[gear.base]!r} rad/s, {gear.follower} "
                                 f"{speed[gear.follower]!r} rad/s")
    for clutch in driveline.clutches:
        if clutch.params["initial.locked"] and speed[clutch.base] != speed[clutch.follower]:
            raise ParameterError(f"shafts.{clutch.follower}.initial_speed",
                                 speed[clutch.follower],
                                 f"must equal shafts.{clutch.base}.initial_speed "
                                 f"({speed[clutch.base]:g}) when clutch '{clutch.name}' "
                                 "starts locked")
