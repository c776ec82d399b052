"""The parameter contract as ROS 2 parameters: declaration with descriptors, reading back."""

import array

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from clutch_sim.config.schema import (
    AT_START,
    BOOL,
    ENUM,
    FLOAT,
    FLOAT_LIST,
    INT,
    PARAMETERS,
    PATH,
    STRING,
    ParamSpec,
)

_TYPES = {FLOAT: ParameterType.PARAMETER_DOUBLE, INT: ParameterType.PARAMETER_INTEGER,
          FLOAT_LIST: ParameterType.PARAMETER_DOUBLE_ARRAY, BOOL: ParameterType.PARAMETER_BOOL,
          ENUM: ParameterType.PARAMETER_STRING, STRING: ParameterType.PARAMETER_STRING,
          PATH: ParameterType.PARAMETER_STRING}
_APPLIES = {"live": "takes effect at the next step",
            "on_reset": "takes effect at the next ~/reset",
            "at_start": "read-only while running"}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Description with unit, choices and when a change takes effect; the range as
    `additional_constraints` text. Every parameter is dynamically typed and carries no ROS
    range that rclpy would enforce itself, so that `10000` in a params file is read as 10000.0
    and every refusal, at start or from `ros2 param set`, comes from the one validator with
    the same text."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    choices = f" One of: {', '.join(spec.choices)}." if spec.choices else ""
    return ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind],
        description=f"{spec.description}{unit}.{choices} {_APPLIES[spec.applies]}.",
        additional_constraints=spec.range_text, read_only=spec.applies == AT_START,
        dynamic_typing=True)


def declare_all(node) -> None:
    """Declare every parameter with its default; params-file overrides apply here."""
    for spec in PARAMETERS:
        default = list(spec.default) if spec.kind == FLOAT_LIST else spec.default
        node.declare_parameter(spec.name, default, descriptor(spec))


def plain_value(value: object) -> object:
    """ROS parameter value to the validator's types (double arrays come as array.array)."""
    if isinstance(value, array.array):
        return list(value)
    return value


def current_values(node) -> dict[str, object]:
    return {spec.name: plain_value(node.get_parameter(spec.name).value) for spec in PARAMETERS}


def override_argument(name: str, value: object) -> str:
    """`name:=value` as `--ros-args -p` takes it (booleans lower case)."""
    return f"{name}:={str(value).lower() if isinstance(value, bool) else value}"
