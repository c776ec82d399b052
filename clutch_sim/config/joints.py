"""The plant's JointState joints: the shafts, and one actuator per clutch.

The single clutch's are named by `joints.*`; a driveline's are its shafts and clutches, by
name. `joints.effort_command_joints` says which joints have an effort command interface in a
ros2_control system, the plant's and maybe another system's (clutch_sim.run.joint_commands
reads its messages).
"""

from collections.abc import Mapping

from clutch_sim.config.schema import PARAMETERS_BY_NAME
from clutch_sim.config.values import ParameterError

EFFORT_COMMAND_JOINTS = "joints.effort_command_joints"
POSITION_COMMAND_JOINTS = "joints.position_command_joints"
SERVO = "electromechanical"  # the actuator model commanded by a position


def shaft_joints(params: Mapping[str, object]) -> tuple[str, ...]:
    driveline = getattr(params, "driveline", None)
    if driveline is None:
        return params["joints.base_name"], params["joints.follower_name"]
    return tuple(shaft.name for shaft in driveline.shafts)


def actuator_joints(params: Mapping[str, object]) -> tuple[str, ...]:
    """One per clutch, named after it in a driveline."""
    driveline = getattr(params, "driveline", None)
    if driveline is None:
        return (params["joints.actuator_name"],)
    return tuple(clutch.name for clutch in driveline.clutches)


def plant_joints(params: Mapping[str, object]) -> tuple[str, ...]:
    """Every joint of the plant: the shafts, then the actuators."""
    return (*shaft_joints(params), *actuator_joints(params))


def servo_joints(params: Mapping[str, object]) -> tuple[str, ...]:
    """The actuator joints of electromechanical clutches: commanded by a position."""
    driveline = getattr(params, "driveline", None)
    if driveline is None:
        return actuator_joints(params) if params["actuator.model"] == SERVO else ()
    return tuple(c.name for c in driveline.clutches if c.params["actuator.model"] == SERVO)


def resolved_effort_command_joints(values: Mapping[str, object],
                                   given: Mapping[str, object]) -> tuple[str, ...]:
    """The listed joints, or, not given, the actuator joints alone less the servos' (the
    value a validated parameter set holds)."""
    if EFFORT_COMMAND_JOINTS in given:
        return values[EFFORT_COMMAND_JOINTS]
    return tuple(name for name in actuator_joints(values) if name not in servo_joints(values))


def resolved_position_command_joints(values: Mapping[str, object],
                                     given: Mapping[str, object]) -> tuple[str, ...]:
    """The listed joints, or, not given, the servo joints."""
    if POSITION_COMMAND_JOINTS in given:
        return values[POSITION_COMMAND_JOINTS]
    return servo_joints(values)


def _raw_servo_clutches(values: Mapping[str, object]) -> list[str]:
    """From raw dotted values: the actuator joints of electromechanical clutches."""
    top = values.get("actuator.model")
    clutches = values.get("driveline.clutches")
    if isinstance(clutches, list) and clutches:
        return [str(name) for name in clutches
                if values.get(f"clutches.{name}.actuator.model", top) == SERVO]
    return [str(values.get("joints.actuator_name",
                           PARAMETERS_BY_NAME["joints.actuator_name"].default))
            ] if top == SERVO else []


def implied_effort_command_joints(values: Mapping[str, object]) -> list[str]:
    """What `joints.effort_command_joints` means when not given, from raw dotted values (a
    node declares it with this value, so `ros2 param get` shows what applies)."""
    clutches = values.get("driveline.clutches")
    if isinstance(clutches, list) and clutches:
        joints = [str(name) for name in clutches]
    else:
        joints = [str(values.get("joints.actuator_name",
                                 PARAMETERS_BY_NAME["joints.actuator_name"].default))]
    servos = _raw_servo_clutches(values)
    return [name for name in joints if name not in servos]


def implied_position_command_joints(values: Mapping[str, object]) -> list[str]:
    """What `joints.position_command_joints` means when not given, from raw dotted values."""
    return _raw_servo_clutches(values)


def check_joints(params) -> None:
    """The plant's joint names are distinct; only a servo takes a position command."""
    joints = plant_joints(params)
    if params.driveline is None and len(set(joints)) < len(joints):
        raise ParameterError("joints.actuator_name", params["joints.actuator_name"],
                             "must differ from joints.base_name and joints.follower_name")
    servos = servo_joints(params)
    for name in params[EFFORT_COMMAND_JOINTS]:
        if name in servos:
            raise ParameterError(EFFORT_COMMAND_JOINTS, params[EFFORT_COMMAND_JOINTS],
                                 f"'{name}' takes no effort: an electromechanical actuator "
                                 "takes its travel as a position (joints."
                                 "position_command_joints)")
    for name in params[POSITION_COMMAND_JOINTS]:
        if name in joints and name not in servos:
            raise ParameterError(POSITION_COMMAND_JOINTS, params[POSITION_COMMAND_JOINTS],
                                 f"'{name}' takes no position command (only an "
                                 "electromechanical actuator's joint does)")
        if name in params[EFFORT_COMMAND_JOINTS] and name in joints:
            raise ParameterError(POSITION_COMMAND_JOINTS, params[POSITION_COMMAND_JOINTS],
                                 f"'{name}' is in joints.effort_command_joints too: a joint "
                                 "takes one command")


def foreign_command_joints(params) -> list[str]:
    """The listed effort and position command joints that are none of the plant's: another
    system's in the same ros2_control block (or a typo), their values skipped."""
    joints = plant_joints(params)
    return [name for name in (*params[EFFORT_COMMAND_JOINTS], *params[POSITION_COMMAND_JOINTS])
            if name not in joints]
