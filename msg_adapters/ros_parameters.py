"""The parameter contract as ROS 2 parameters: declaration with descriptors, reading back."""

import array

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from clutch_sim.config.driveline import (
    CLUTCH_PARAMETERS,
    SHAFT_FIELDS,
    SPRING_FIELDS,
    is_driveline_name,
    is_graph_name,
    is_replaced_name,
)
from clutch_sim.config.impairments import KEYS as IMPAIRMENT_KEYS
from clutch_sim.config.impairments import NAMES as IMPAIRMENT_NAMES
from clutch_sim.config.impairments import PUBLISH_TRUTH, is_impairment_name
from clutch_sim.config.impairments import SECTION as IMPAIRMENTS
from clutch_sim.config.joints import (
    EFFORT_COMMAND_JOINTS,
    POSITION_COMMAND_JOINTS,
    implied_effort_command_joints,
    implied_position_command_joints,
)
from clutch_sim.config.parameters import TRIGGER_TOPIC, implied_trigger_topic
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
    STRING_LIST,
    ParamSpec,
)

_TYPES = {FLOAT: ParameterType.PARAMETER_DOUBLE, INT: ParameterType.PARAMETER_INTEGER,
          FLOAT_LIST: ParameterType.PARAMETER_DOUBLE_ARRAY, BOOL: ParameterType.PARAMETER_BOOL,
          ENUM: ParameterType.PARAMETER_STRING, STRING: ParameterType.PARAMETER_STRING,
          PATH: ParameterType.PARAMETER_STRING,
          STRING_LIST: ParameterType.PARAMETER_STRING_ARRAY}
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


def declare_all(node, overrides: dict[str, object]) -> None:
    """Declare every parameter with its default (`joints.effort_command_joints`: the one
    the `overrides` imply); params-file overrides apply here."""
    for spec in PARAMETERS:
        default = list(spec.default) if spec.kind in (FLOAT_LIST, STRING_LIST) else spec.default
        if spec.name == EFFORT_COMMAND_JOINTS:
            default = implied_effort_command_joints(overrides)
        elif spec.name == POSITION_COMMAND_JOINTS:
            default = implied_position_command_joints(overrides)
        elif spec.name == TRIGGER_TOPIC:
            default = implied_trigger_topic(overrides)
        node.declare_parameter(spec.name, default, descriptor(spec))


def plain_value(value: object) -> object:
    """ROS parameter value to the validator's types (double arrays come as array.array)."""
    if isinstance(value, array.array):
        return list(value)
    return value


def declare_driveline(node, overrides: dict[str, object]) -> list[str]:
    """Declare a driveline's parameters: those a parameters file or `-p` gives (their names
    are the driveline's own), and, not set, every other shaft field, clutch parameter and
    live spring field of the listed shafts, clutches and springs, so `ros2 param set` can
    give one live. All dynamically typed, the graph read-only. Returns every name
    declared."""
    given = [name for name in overrides if is_driveline_name(name)]
    listed = {section: overrides.get(f"driveline.{section}", [])
              for section in ("shafts", "clutches", "springs")}
    settable = [f"shafts.{shaft}.{field}" for shaft in _names(listed["shafts"])
                for field in SHAFT_FIELDS]
    settable += [f"clutches.{clutch}.{name}" for clutch in _names(listed["clutches"])
                 for name in CLUTCH_PARAMETERS]
    settable += [f"springs.{spring}.{field}" for spring in _names(listed["springs"])
                 for field, spec in SPRING_FIELDS.items() if spec.applies != AT_START]
    declared = given + [name for name in settable if name not in overrides]
    for name in declared:
        graph = is_graph_name(name)
        node.declare_parameter(name, overrides.get(name), ParameterDescriptor(
            name=name, dynamic_typing=True, read_only=graph,
            description="driveline graph: read-only while running" if graph else
            "driveline section (docs/drivelines.md); unset: the top-level value. Takes "
            "effect at the next step."))
    return declared


# An impairment's keys fixed at start (its stream and queue are made then), and the section's
# own; the rest are live.
_IMPAIRMENT_FIXED = ("topic", "field", "joint", "seed", "delay")


def declare_impairments(node, overrides: dict[str, object]) -> list[str]:
    """Declare the `impairments.*` parameters (docs/impairments.md): those given, and, not
    given, every other key of each listed impairment, so `ros2 param set` can give a live
    one (bias, noise_std, quantization, hold_periods, stuck_at, drop_rate). All dynamically
    typed; names, publish_truth, topic, field, joint, seed and delay read-only. Returns
    every name declared."""
    given = [name for name in overrides if is_impairment_name(name)]
    listed = _names(overrides.get(IMPAIRMENT_NAMES, []))
    settable = [f"{IMPAIRMENTS}.{name}.{key}" for name in listed for key in IMPAIRMENT_KEYS]
    declared = given + [name for name in settable if name not in overrides]
    for name in declared:
        key = name.rsplit(".", 1)[-1]
        fixed = name in (IMPAIRMENT_NAMES, PUBLISH_TRUTH) or key in _IMPAIRMENT_FIXED
        node.declare_parameter(name, overrides.get(name), ParameterDescriptor(
            name=name, dynamic_typing=True, read_only=fixed,
            description="impairments section (docs/impairments.md): "
            + ("read-only while running" if fixed else "takes effect at the next period")))
    return declared


def _names(listed: object) -> list[str]:
    """The names of a driveline list as given (the validator refuses a malformed one)."""
    return [n for n in listed if isinstance(n, str)] if isinstance(listed, list) else []


def current_values(node, driveline_names: list[str] = (), given: set[str] = frozenset(),
                   impairment_names: list[str] = ()) -> dict[str, object]:
    """The node's parameter values for the validator. With a driveline, the single-clutch
    parameters it replaces are left out unless `given` (then the validator refuses them).
    `driveline_names`, `impairment_names`: those sections' names declared (the unset ones
    are left out: the top-level value or no effect holds)."""
    values = {spec.name: plain_value(node.get_parameter(spec.name).value) for spec in PARAMETERS
              if not (driveline_names and is_replaced_name(spec.name)
                      and spec.name not in given)}
    for name in (*driveline_names, *impairment_names):
        value = node.get_parameter(name).value
        if value is not None:
            values[name] = plain_value(value)
    return values


def override_argument(name: str, value: object) -> str:
    """`name:=value` as `--ros-args -p` takes it (booleans lower case)."""
    return f"{name}:={str(value).lower() if isinstance(value, bool) else value}"
