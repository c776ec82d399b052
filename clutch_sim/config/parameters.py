"""Validation of a parameter set against the contract in `parameter_schema`.

`validate()` either returns a complete, typed, read-only `Params` or raises one
`ParameterError` that names the parameter, its value and the rule it breaks.
"""

import difflib
import itertools
import math
from collections.abc import Mapping

from clutch_sim.config.schema import (
    BOOL,
    ENUM,
    FLOAT,
    FLOAT_LIST,
    INT,
    PARAMETERS,
    PARAMETERS_BY_NAME,
    PATH,
    STRING,
    ParamSpec,
    defaults,
)


class ParameterError(ValueError):
    """A parameter value breaks a rule. `str()` is the whole user-facing message."""

    def __init__(self, name: str, value: object, rule: str):
        self.name = name
        self.value = value
        self.rule = rule
        super().__init__(f"parameter '{name}' = {_show(value)}: {rule}")


class Params(Mapping):
    """A validated, complete parameter set, read by dotted name: `params["plant.base_inertia"]`."""

    def __init__(self, values: dict[str, object]):
        self._values = dict(values)

    def __getitem__(self, name: str) -> object:
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def replace(self, changes: Mapping[str, object]) -> "Params":
        """A validated copy with `changes` applied (raises ParameterError)."""
        return validate({**self._values, **changes})

    def to_dict(self) -> dict[str, object]:
        """Plain values (lists for vectors), e.g. for YAML or JSON."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self._values.items()}


def _show(value: object) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, str):
        return repr(value)
    return str(value)


def unknown_parameter(name: str, value: object) -> ParameterError:
    """The refusal of a name that is no parameter, with the closest one as a hint."""
    close = difflib.get_close_matches(name, PARAMETERS_BY_NAME, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return ParameterError(name, value, f"unknown parameter{hint}")


def validate(values: Mapping[str, object]) -> Params:
    """Check `values` (dotted names; missing ones take their defaults) and return Params."""
    for name in values:
        if name not in PARAMETERS_BY_NAME:
            raise unknown_parameter(name, values[name])
    merged = defaults()
    for spec in PARAMETERS:
        if spec.name in values:
            merged[spec.name] = _coerce(spec, values[spec.name])
    for spec in PARAMETERS:
        _check_range(spec, merged[spec.name])
    _check_cross_rules(merged)
    return Params(merged)


def _coerce(spec: ParamSpec, value: object) -> object:
    """Type check one value; ints are accepted where floats are expected."""
    if spec.kind == FLOAT:
        return _finite_float(spec.name, value)
    if spec.kind == INT:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(spec.name, value, "must be a whole number")
        return value
    if spec.kind == FLOAT_LIST:
        if not isinstance(value, (list, tuple)):
            raise ParameterError(spec.name, value, "must be a list of numbers")
        return tuple(_finite_float(spec.name, v, whole=value) for v in value)
    if spec.kind == BOOL:
        if not isinstance(value, bool):
            raise ParameterError(spec.name, value, "must be true or false")
        return value
    if spec.kind == ENUM:
        if value not in spec.choices:
            raise ParameterError(spec.name, value, "must be one of " + ", ".join(spec.choices))
        return value
    if spec.kind == STRING:
        if not isinstance(value, str) or not value.strip():
            raise ParameterError(spec.name, value, "must be a non-empty string")
        return value
    if spec.kind == PATH:
        if not isinstance(value, str):
            raise ParameterError(spec.name, value, "must be a string")
        return value
    raise AssertionError(f"unhandled kind {spec.kind}")


def _finite_float(name: str, value: object, whole: object = None) -> float:
    shown = value if whole is None else whole
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, shown, "must be a number")
    if not math.isfinite(value):
        raise ParameterError(name, shown, "must be finite")
    return float(value)


def _check_range(spec: ParamSpec, value: object) -> None:
    if spec.kind not in (FLOAT, INT, FLOAT_LIST):
        return
    for number in value if spec.kind == FLOAT_LIST else (value,):
        low = spec.minimum
        if low is not None and (number < low or (spec.minimum_exclusive and number == low)):
            word = "greater than" if spec.minimum_exclusive else "at least"
            raise ParameterError(spec.name, value, f"must be {word} {low:g}")
        high = spec.maximum
        if high is not None and (number > high or (spec.maximum_exclusive and number == high)):
            word = "less than" if spec.maximum_exclusive else "at most"
            raise ParameterError(spec.name, value, f"must be {word} {high:g}")


def _check_cross_rules(p: dict[str, object]) -> None:
    """Rules that involve more than one parameter."""
    if p["geometry.inner_diameter"] >= p["geometry.outer_diameter"]:
        raise ParameterError(
            "geometry.inner_diameter", p["geometry.inner_diameter"],
            f"must be less than geometry.outer_diameter ({p['geometry.outer_diameter']:g})")
    _check_friction_tables(p)
    ratio = p["sim.step_rate"] / p["sim.publish_rate"]
    if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ParameterError(
            "sim.step_rate", p["sim.step_rate"],
            f"must be a whole multiple of sim.publish_rate ({p['sim.publish_rate']:g})")
    if p["initial.locked"] and p["initial.base_speed"] != p["initial.follower_speed"]:
        raise ParameterError(
            "initial.follower_speed", p["initial.follower_speed"],
            f"must equal initial.base_speed ({p['initial.base_speed']:g}) when initial.locked "
            "is true")
    _check_within_limits(p)
    if p["joints.base_name"] == p["joints.follower_name"]:
        raise ParameterError("joints.follower_name", p["joints.follower_name"],
                             "must differ from joints.base_name")


def _check_friction_tables(p: dict[str, object]) -> None:
    """The rules of the block reference for the tables the chosen friction model uses."""
    model = p["friction.model"]
    minimum_points = 3 if p["friction.interpolation"] == "smooth" else 2
    kinetic_vector = p["friction.kinetic_coefficient_vector"]
    static_vector = p["friction.static_coefficient_vector"]
    if model in ("fixed", "velocity"):
        kinetic_values = (
            (p["friction.kinetic_coefficient"],) if model == "fixed" else kinetic_vector)
        highest_kinetic = max(kinetic_values)
        if p["friction.static_coefficient"] <= highest_kinetic:
            raise ParameterError(
                "friction.static_coefficient", p["friction.static_coefficient"],
                f"must be greater than the kinetic coefficient ({highest_kinetic:g})")
    if model in ("velocity", "temperature_velocity"):
        _check_breakpoints(p, "friction.relative_velocity_vector", minimum_points)
    if model in ("temperature", "temperature_velocity"):
        _check_breakpoints(p, "friction.temperature_vector", minimum_points)
    if model == "velocity":
        _check_length(p, "friction.kinetic_coefficient_vector",
                      "friction.relative_velocity_vector")
    if model == "temperature":
        _check_length(p, "friction.kinetic_coefficient_vector", "friction.temperature_vector")
    if model in ("temperature", "temperature_velocity"):
        _check_length(p, "friction.static_coefficient_vector", "friction.temperature_vector")
    if model == "temperature_velocity":
        rows = len(p["friction.temperature_vector"])
        columns = len(p["friction.relative_velocity_vector"])
        matrix = p["friction.kinetic_coefficient_matrix"]
        if len(matrix) != rows * columns:
            raise ParameterError(
                "friction.kinetic_coefficient_matrix", matrix,
                f"must have {rows} x {columns} = {rows * columns} values (rows = "
                "temperature_vector, columns = relative_velocity_vector), has "
                f"{len(matrix)}")
    if model in ("temperature", "temperature_velocity"):
        temperatures = p["friction.temperature_vector"]
        for row, static in enumerate(static_vector):
            if model == "temperature":
                kinetic_row = (kinetic_vector[row],)
            else:
                columns = len(p["friction.relative_velocity_vector"])
                kinetic_row = p["friction.kinetic_coefficient_matrix"][
                    row * columns:(row + 1) * columns]
            if static <= max(kinetic_row):
                raise ParameterError(
                    "friction.static_coefficient_vector", static_vector,
                    f"must be greater than the kinetic coefficient ({max(kinetic_row):g}) at "
                    f"temperature {temperatures[row]:g} K")


def _check_breakpoints(p: dict[str, object], name: str, minimum_points: int) -> None:
    points = p[name]
    if len(points) < minimum_points:
        raise ParameterError(
            name, points,
            f"needs at least {minimum_points} breakpoints for "
            f"{p['friction.interpolation']} interpolation")
    if any(b <= a for a, b in itertools.pairwise(points)):
        raise ParameterError(name, points, "breakpoints must be strictly increasing")


def _check_length(p: dict[str, object], name: str, breakpoints_name: str) -> None:
    if len(p[name]) != len(p[breakpoints_name]):
        raise ParameterError(
            name, p[name],
            f"must have as many values as {breakpoints_name} ({len(p[breakpoints_name])})")


# Parameters whose magnitude the limits bound: name -> the limit parameter.
_LIMITED_BY = {"plant.drive_torque": "limits.max_torque",
               "plant.load_torque": "limits.max_torque",
               "initial.base_speed": "limits.max_speed",
               "initial.follower_speed": "limits.max_speed",
               "thermal.initial_temperature": "limits.max_temperature",
               "thermal.ambient_temperature": "limits.max_temperature"}


def _check_within_limits(p: dict[str, object]) -> None:
    for name, limit_name in _LIMITED_BY.items():
        if abs(p[name]) > p[limit_name]:
            raise ParameterError(name, p[name],
                                 f"must be within {limit_name} ({p[limit_name]:g})")
