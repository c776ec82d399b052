"""Checks of one parameter value against its spec, and the error that names it."""

import math

from clutch_sim.config.schema import (
    BOOL,
    ENUM,
    FLOAT,
    FLOAT_LIST,
    INT,
    PATH,
    STRING,
    STRING_LIST,
    ParamSpec,
)


class ParameterError(ValueError):
    """A parameter value breaks a rule. `str()` is the whole user-facing message."""

    def __init__(self, name: str, value: object, rule: str):
        self.name = name
        self.value = value
        self.rule = rule
        super().__init__(f"parameter '{name}' = {_show(value)}: {rule}")


def _show(value: object) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, str):
        return repr(value)
    return str(value)


def coerce(spec: ParamSpec, value: object) -> object:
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
    if spec.kind == STRING_LIST:
        if not (isinstance(value, (list, tuple)) and (value or spec.may_be_empty)
                and all(isinstance(v, str) and v.strip() for v in value)):
            raise ParameterError(spec.name, value, "must be a list of non-empty strings")
        if len(set(value)) != len(value):
            raise ParameterError(spec.name, value, "must not name one entry twice")
        return tuple(value)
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


def check_range(spec: ParamSpec, value: object) -> None:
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
