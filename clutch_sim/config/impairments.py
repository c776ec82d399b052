"""The `impairments:` section: seeded effects on what the node publishes and on what it
receives, per signal (issue 25).

    impairments:
      names: [speed_sensor, torque_estimate, force_link]
      speed_sensor: {topic: joint_states, field: velocity, joint: base_shaft, bias: 0.2,
                     noise_std: 0.5, quantization: 0.10471975511965977, seed: 1}
      torque_estimate: {topic: clutch_torque, field: data, hold_periods: 10, delay: 0.005,
                        seed: 2}
      force_link: {topic: normal_force, delay: 0.002, drop_rate: 0.001, seed: 3}
      publish_truth: false

An impairment with a `field` has value effects (bias, noise_std, quantization,
hold_periods, stuck_at) on that field and may have message effects (delay, drop_rate) on
its topic too; one without a field has message effects only.
"""

import dataclasses
import difflib
import re
from collections.abc import Mapping
from dataclasses import dataclass

from clutch_sim.config.schema import FLOAT, INT, ParamSpec
from clutch_sim.config.values import ParameterError, check_range, coerce


@dataclass(frozen=True)
class Impairment:
    """One impairment as configured, values in the field's own units (Temperature: degrees
    Celsius). No effect where a value is left at its default."""

    name: str
    topic: str  # a state topic or a command topic of the plant, as the node names it
    field: str = ""  # '' for message effects only; 'data', 'position', 'velocity', ...
    joint: str = ""  # the joint of a JointState field
    bias: float = 0.0  # added
    noise_std: float = 0.0  # Gaussian, standard deviation
    quantization: float = 0.0  # step q of q round(x / q), ties to even; 0: off
    hold_periods: int = 1  # the value updated every N publish periods, held between
    stuck_at_s: float | None = None  # simulated time from which the field sticks
    delay_periods: int = 0  # whole publish periods (the `delay` in s / the period)
    drop_rate: float = 0.0  # the probability that a message is dropped
    seed: int = 0

    @property
    def has_value_effects(self) -> bool:
        return bool(self.field)

    @property
    def has_message_effects(self) -> bool:
        return self.delay_periods > 0 or self.drop_rate > 0.0


@dataclass(frozen=True)
class Impairments:
    """Every impairment in `names` order, and whether their exact values are published."""

    items: tuple[Impairment, ...] = ()
    publish_truth: bool = False

    def __bool__(self) -> bool:
        return bool(self.items)


NO_IMPAIRMENTS = Impairments()
_NO_EFFECT = Impairment("", "")  # every value at its default


# Parsing the dotted values `impairments.*` of a parameter set.

SECTION = "impairments"
NAMES = "impairments.names"
PUBLISH_TRUTH = "impairments.publish_truth"
_RESERVED = ("names", "publish_truth")
# A ROS name token: the name becomes part of a topic name (~/truth/impairments/<name>).
_NAME_TOKEN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
JOINT_STATE_FIELDS = ("position", "velocity", "effort")
# A queue longer than this (100 s at 1 kHz) is no link: it bounds a delay queue's memory.
MAX_DELAY_PERIODS = 100_000
_INT64_MAX = 2**63 - 1  # a ROS integer parameter
# The numeric keys, checked like parameters of the schema (a bool is no number).
_NUMBERS = {
    "bias": ParamSpec("bias", FLOAT, 0.0, "field unit", "added"),
    "noise_std": ParamSpec("noise_std", FLOAT, 0.0, "field unit", "Gaussian noise",
                           minimum=0.0, maximum=1e6),
    "quantization": ParamSpec("quantization", FLOAT, 0.0, "field unit", "step; 0: off",
                              minimum=0.0, maximum=1e6),
    "hold_periods": ParamSpec("hold_periods", INT, 1, "", "periods a value is held",
                              minimum=1, maximum=_INT64_MAX),
    "stuck_at": ParamSpec("stuck_at", FLOAT, None, "s", "when the field sticks",
                          minimum=0.0),
    "delay": ParamSpec("delay", FLOAT, 0.0, "s", "message delay", minimum=0.0),
    "drop_rate": ParamSpec("drop_rate", FLOAT, 0.0, "1", "probability of a drop",
                           minimum=0.0, maximum=1.0),
    "seed": ParamSpec("seed", INT, 0, "", "random stream seed", minimum=0,
                      maximum=_INT64_MAX),
}
MIN_QUANTIZATION = 1e-12
_STRINGS = ("topic", "field", "joint")
KEYS = (*_STRINGS, *_NUMBERS)
# Each value effect's key -> the Impairment attribute it sets.
VALUE_EFFECTS = {"bias": "bias", "noise_std": "noise_std", "quantization": "quantization",
                 "hold_periods": "hold_periods", "stuck_at": "stuck_at_s"}
MESSAGE_EFFECTS = ("delay", "drop_rate")
_NOT_SET = "(not set)"


def is_impairment_name(name: str) -> bool:
    return name.split(".", 1)[0] == SECTION


def parse_impairments(values: Mapping[str, object], publish_rate_hz: float) -> Impairments:
    """The Impairments of the dotted `impairments.*` values (in `impairments.names` order),
    delays counted in periods of `publish_rate_hz` (the validated sim.publish_rate). Topics,
    fields and joints are checked against the plant later
    (clutch_sim.run.impairment_topics). Raises ParameterError."""
    names = _name_list(values.get(NAMES, []))
    sections: dict[str, dict[str, object]] = {name: {} for name in names}
    publish_truth = False
    for key, value in values.items():
        if key == NAMES:
            continue
        if key == PUBLISH_TRUTH:
            if not isinstance(value, bool):
                raise ParameterError(key, value, "must be true or false")
            publish_truth = value
            continue
        name, _, field = key.partition(".")[2].partition(".")
        if not field:
            raise ParameterError(key, value, "must be a mapping: names, publish_truth and "
                                             "one section per listed impairment")
        if name not in sections:
            raise ParameterError(key, value, f"'{name}' is not listed in {NAMES}")
        sections[name][field] = value
    for name, fields in sections.items():
        if not fields:
            raise ParameterError(NAMES, names, f"impairment '{name}' has no section "
                                               f"'{SECTION}.{name}'")
    return Impairments(tuple(_impairment(name, sections[name], publish_rate_hz)
                             for name in names), publish_truth)


def _name_list(listed: object) -> list[str]:
    if not isinstance(listed, (list, tuple)) or not all(isinstance(n, str) for n in listed):
        raise ParameterError(NAMES, listed, "must be a list of impairment names")
    for name in listed:
        if not _NAME_TOKEN.fullmatch(name) or "__" in name:
            raise ParameterError(NAMES, listed, f"'{name}' is not a valid ROS name token "
                                                "(letters, digits and single underscores, "
                                                "starting with a letter)")
        if name in _RESERVED:
            raise ParameterError(NAMES, listed, f"'{name}' is reserved: impairments.{name} "
                                                "is a parameter of the section")
        if listed.count(name) > 1:
            raise ParameterError(NAMES, listed, f"names '{name}' twice")
    return list(listed)


def _impairment(name: str, fields: dict[str, object], publish_rate_hz: float) -> Impairment:
    prefix = f"{SECTION}.{name}"
    for key, value in fields.items():
        if key not in KEYS:
            close = difflib.get_close_matches(key, KEYS, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise ParameterError(f"{prefix}.{key}", value, f"unknown parameter ({hint}an "
                                 "impairment takes " + ", ".join(KEYS) + ")")
    if "topic" not in fields:
        raise ParameterError(f"{prefix}.topic", _NOT_SET, "every impairment needs its topic")
    text = {key: _string(f"{prefix}.{key}", fields[key], may_be_empty=key != "topic")
            for key in _STRINGS if key in fields}
    number = {key: _number(f"{prefix}.{key}", key, fields[key])
              for key in _NUMBERS if key in fields}
    field, joint = text.get("field", ""), text.get("joint", "")
    quantization = number.get("quantization", 0.0)
    if 0.0 < quantization < MIN_QUANTIZATION:
        raise ParameterError(f"{prefix}.quantization", quantization,
                             f"must be 0 (off) or at least {MIN_QUANTIZATION:g}")
    if joint and field not in JOINT_STATE_FIELDS:
        raise ParameterError(f"{prefix}.joint", joint, "takes a JointState field ("
                             + ", ".join(JOINT_STATE_FIELDS) + "), and field is "
                             + (repr(field) if field else "not set"))
    impairment = Impairment(
        name, text["topic"], field, joint, number.get("bias", 0.0),
        number.get("noise_std", 0.0), quantization, number.get("hold_periods", 1),
        number.get("stuck_at"),
        _delay_periods(f"{prefix}.delay", number.get("delay", 0.0), publish_rate_hz),
        number.get("drop_rate", 0.0), number.get("seed", 0))
    _check_effects(prefix, impairment, fields)
    return impairment


def _string(name: str, value: object, may_be_empty: bool) -> str:
    if not isinstance(value, str) or not (value.strip() or (may_be_empty and not value)):
        raise ParameterError(name, value, "must be a non-empty string"
                             + (" (leave it out for none)" if may_be_empty else ""))
    return value


def _number(name: str, key: str, value: object) -> object:
    spec = dataclasses.replace(_NUMBERS[key], name=name)
    checked = coerce(spec, value)
    check_range(spec, checked)
    return checked


def _delay_periods(name: str, delay_s: float, publish_rate_hz: float) -> int:
    periods = delay_s * publish_rate_hz
    whole = round(periods)
    if abs(periods - whole) > 1e-9 * periods:
        raise ParameterError(name, delay_s, f"must be a whole number of publish periods "
                                            f"({1.0 / publish_rate_hz:g} s at sim.publish_rate "
                                            f"{publish_rate_hz:g} Hz); it is {periods:.6g}")
    if whole > MAX_DELAY_PERIODS:
        raise ParameterError(name, delay_s, f"must be at most {MAX_DELAY_PERIODS} publish "
                                            f"periods ({MAX_DELAY_PERIODS / publish_rate_hz:g} s "
                                            f"at sim.publish_rate {publish_rate_hz:g} Hz)")
    return whole


def value_effects(impairment: Impairment) -> list[str]:
    """The keys of the value effects the impairment has (values off their no-effect
    default)."""
    return [key for key, attribute in VALUE_EFFECTS.items()
            if getattr(impairment, attribute) != getattr(_NO_EFFECT, attribute)]


def _check_effects(prefix: str, impairment: Impairment, fields: dict[str, object]) -> None:
    """Value effects need a field; a field needs a value effect declared (a live change to
    no effect stays accepted); an impairment declares some effect."""
    declared = [key for key in VALUE_EFFECTS if key in fields]
    effects = value_effects(impairment)
    if effects and not impairment.field:
        raise ParameterError(f"{prefix}.{effects[0]}", fields[effects[0]],
                             "is a value effect: it needs a field (the message field it "
                             "changes, e.g. field: data)")
    if impairment.field and not declared:
        raise ParameterError(f"{prefix}.field", impairment.field,
                             "has no value effect (" + ", ".join(VALUE_EFFECTS) + "): drop "
                             "the field for message effects only")
    if not impairment.field and not any(key in fields for key in MESSAGE_EFFECTS):
        raise ParameterError(f"{prefix}.topic", impairment.topic,
                             f"impairment '{impairment.name}' has no effect: give it a field "
                             "with value effects, or delay or drop_rate")



def check_fixed_at_start(before: Impairments, after: Impairments,
                         values: Mapping[str, object]) -> None:
    """Refuse a live change of an impairment's seed or delay (its stream and its queue are
    made at start): `after` parsed from the dotted `values`."""
    was = {impairment.name: impairment for impairment in before.items}
    for impairment in after.items:
        old = was.get(impairment.name)
        if old is None:
            continue
        for key, attribute, unit in (("seed", "seed", ""),
                                     ("delay", "delay_periods", " publish periods")):
            if getattr(old, attribute) != getattr(impairment, attribute):
                name = f"{SECTION}.{impairment.name}.{key}"
                raise ParameterError(name, values.get(name, _NUMBERS[key].default),
                                     f"is fixed at start (it is {getattr(old, attribute)}"
                                     f"{unit}): restart with the new value")
