"""The topics an impairment may name, with their message types, and the check of a parameter
set's impairments against its plant: topics, fields and joints by name (issue 25)."""

from clutch_sim.config.impairments import JOINT_STATE_FIELDS, VALUE_EFFECTS, value_effects
from clutch_sim.config.joints import (
    EFFORT_COMMAND_JOINTS,
    POSITION_COMMAND_JOINTS,
    actuator_joints,
    plant_joints,
    shaft_joints,
)
from clutch_sim.config.values import ParameterError
from clutch_sim.run.commands import accepted_commands
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.recording_names import is_node_role, state_roles
from clutch_sim.run.signals import BOOL_TOPICS

JOINT_STATE = "JointState"
TEMPERATURE = "Temperature"
FLOAT64 = "Float64"
BOOL = "Bool"
# The numeric fields of each message type that an impairment may change.
MESSAGE_FIELDS = {JOINT_STATE: JOINT_STATE_FIELDS, TEMPERATURE: ("temperature",),
                  FLOAT64: ("data",), BOOL: ("data",)}
JOINT_STATES = "joint_states"
TEMPERATURE_TOPIC = "temperature"


def state_topic_types(params) -> dict[str, str]:
    """Every state topic of the plant by role (recording_names.state_roles, in its order)
    with its message type: joint_states JointState, a clutch's temperature Temperature, its
    locked, engaged and faulted Bool, the rest Float64."""
    return {role: _message_type(role) for role in state_roles(params)}


def _message_type(role: str) -> str:
    if role == JOINT_STATES:
        return JOINT_STATE
    topic = role.rsplit("/", 1)[-1]  # a driveline clutch's `<clutch>/<topic>`
    if topic == TEMPERATURE_TOPIC:
        return TEMPERATURE
    return BOOL if topic in BOOL_TOPICS else FLOAT64


def impairable_topics(params) -> dict[str, str]:
    """The topics an impairment may name, with their message types: the state topics
    (without the node's own ground truth, ~/truth/...), then the commands the plant takes
    (Float64) and ros2_control's joint_commands (JointState)."""
    states = {role: kind for role, kind in state_topic_types(params).items()
              if not is_node_role(role)}
    return {**states, **dict.fromkeys(accepted_commands(params), FLOAT64),
            JOINT_COMMANDS_TOPIC: JOINT_STATE}


def field_joints(params, topic: str, field: str) -> tuple[str, ...]:
    """The joints whose `field` a JointState topic's impairment may change: joint_states'
    shafts; joint_commands' joints of the plant with that command (in
    joints.effort_command_joints, joints.position_command_joints; none takes a velocity)."""
    if topic != JOINT_COMMANDS_TOPIC:
        return shaft_joints(params)
    listed = {"effort": EFFORT_COMMAND_JOINTS, "position": POSITION_COMMAND_JOINTS}.get(field)
    if listed is None:
        return ()
    joints = plant_joints(params)
    return tuple(joint for joint in params[listed] if joint in joints)


def check_impairments(params) -> None:
    """Each impairment of `params` names a topic of its plant, a numeric field of that
    topic's message type (a JointState field with one of the plant's shaft joints; a Bool
    field with stuck_at only), no field another impairment changes, and message effects on a
    topic no other impairment delays or drops; in triggered mode no drops on joint_states
    (the controller answers it). Raises ParameterError naming the impairment's parameter."""
    topics = impairable_topics(params)
    field_owners: dict[tuple[str, str, str], str] = {}
    message_owners: dict[str, str] = {}
    for impairment in params.impairments.items:
        prefix = f"impairments.{impairment.name}"
        kind = topics.get(impairment.topic)
        if kind is None:
            raise ParameterError(f"{prefix}.topic", impairment.topic,
                                 "is no state or command topic of this plant ("
                                 + ", ".join(topics) + ")")
        if impairment.field:
            _check_field(prefix, impairment, kind, params)
            key = (impairment.topic, impairment.field, impairment.joint)
            if key in field_owners:
                raise ParameterError(f"{prefix}.field", impairment.field,
                                     f"impairment '{field_owners[key]}' changes this field "
                                     "already: one impairment per field")
            field_owners[key] = impairment.name
        if impairment.has_message_effects:
            effect = "delay" if impairment.delay_periods else "drop_rate"
            if impairment.topic in message_owners:
                raise ParameterError(f"{prefix}.{effect}", params[f"{prefix}.{effect}"],
                                     f"impairment '{message_owners[impairment.topic]}' "
                                     f"delays or drops {impairment.topic} already: at most "
                                     "one impairment with message effects per topic")
            message_owners[impairment.topic] = impairment.name
        if (params["sim.mode"] == "triggered" and impairment.topic == JOINT_STATES
                and impairment.drop_rate > 0.0):
            raise ParameterError(f"{prefix}.drop_rate", impairment.drop_rate,
                                 "must be 0 on joint_states in sim.mode triggered: the "
                                 "controller answers every joint_states message")


def _check_field(prefix: str, impairment, kind: str, params) -> None:
    fields = MESSAGE_FIELDS[kind]
    if impairment.field not in fields:
        raise ParameterError(f"{prefix}.field", impairment.field,
                             f"is no numeric field of {impairment.topic} ({kind}: "
                             + ", ".join(fields) + ")")
    joints = field_joints(params, impairment.topic, impairment.field) if kind == JOINT_STATE else ()
    if kind == JOINT_STATE and impairment.joint not in joints:
        needs = ("a JointState field needs one of the plant's shaft joints"
                 if impairment.topic != JOINT_COMMANDS_TOPIC else
                 f"joint_commands' {impairment.field} needs a joint with that command")
        actuator = (impairment.topic != JOINT_COMMANDS_TOPIC
                    and impairment.joint in actuator_joints(params))
        raise ParameterError(f"{prefix}.joint", impairment.joint or "(not set)",
                             f"{needs} (" + (", ".join(joints) or "none") + ")" + (
                                 ": an actuator joint's values are impaired on their own "
                                 "topics (shift_position, applied_normal_force, an actuator "
                                 "model's)" if actuator else ""))
    if kind == BOOL:
        others = [key for key in value_effects(impairment) if key != "stuck_at"]
        if others:
            raise ParameterError(f"{prefix}.{others[0]}",
                                 getattr(impairment, VALUE_EFFECTS[others[0]]),
                                 f"{impairment.topic} is a Bool: it takes message effects and "
                                 "stuck_at only")
