"""Model samples to the node's state messages, serialised once as CDR.

The node publishes these bytes as they are (rclpy's `publish` takes serialised bytes and
then skips converting and serialising a message object, which took about half of a tick,
bench/node_tick.py), and the recorder records the same bytes: a tick encodes its states once
for both.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.impairments import JOINT_STATE_FIELDS
from clutch_sim.config.joints import actuator_joints, shaft_joints
from clutch_sim.config.parameters import Params
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.model.plant import Sample
from clutch_sim.run.recording_names import (
    IMPAIRMENTS_DROPPED,
    STATE_TRUTH_PREFIX,
    impairment_truth_roles,
    linked_state_roles,
    state_roles,
)
from clutch_sim.run.signals import (
    ACTUATOR_SIGNALS,
    BOOL_TOPICS,
    FLOAT_TOPICS,
    SPRING_TOPICS,
    actuator_role,
    actuator_signals,
    temperature_c,
)
from clutch_sim.sim_time import split_ns, to_ns
from msg_adapters.messages import cdr

STATE_TYPES = {"joint_states": JointState, **{t: Float64 for t in FLOAT_TOPICS},
               **{t: Bool for t in BOOL_TOPICS}, "temperature": Temperature}


def state_types(params: Params) -> dict[str, type]:
    """The state topics of the plant by role, with their message types: the single
    clutch's, or a driveline's joint_states and `<clutch>/<topic>` per clutch; then the
    actuator models' and a driveline's springs' (Float64)."""
    if params.driveline is None:  # in the order the single clutch has always published them
        return {**STATE_TYPES, **{role: Float64 for role in state_roles(params)
                                  if role not in STATE_TYPES}}
    return {role: STATE_TYPES.get(role.rsplit("/", 1)[-1], Float64)
            for role in state_roles(params)}


def impairment_types(params: Params) -> dict[str, type]:
    """The topics an impaired run adds (recording_names.impairment_roles) with their message
    types: a truth value Float64, a state topic's exact copy its own type, the dropped
    topics DiagnosticArray."""
    states = state_types(params)
    types = {role: Float64 for role in impairment_truth_roles(params)}
    types.update({STATE_TRUTH_PREFIX + role: states[role] for role in linked_state_roles(params)})
    return {**types, IMPAIRMENTS_DROPPED: DiagnosticArray} if params.impairments else {}


def state_qos(mode: str) -> QoSProfile:
    """The state publishers' QoS in `mode` (sim.mode): reliable and transient-local, so a
    subscriber that joins later still gets the last states (volatile ones match too), 10
    deep; triggered, only the state awaiting an answer."""
    return QoSProfile(depth=1 if mode == "triggered" else 10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def publish_order(roles) -> list[str]:
    """The order a period's state messages go out in: /clock ('clock') first, joint_states
    last, the rest as given; a controller answering joint_states has the period's other
    topics, and with use_sim_time the period's time."""
    others = [role for role in roles if role not in ("clock", "joint_states")]
    return [*(["clock"] if "clock" in roles else []), *others, "joint_states"]


class StateEncoder:
    """The state messages of one publish period as CDR bytes, keyed by role (as
    `state_types` names them), and 'clock' (rosgraph_msgs/Clock) if `with_clock`. All carry
    the sample's stamp."""

    def __init__(self, params: Params, frame_id: str, with_clock: bool = False,
                 stamp_offset_ns: int = 0):
        """Joint names from `params` (a driveline's: its shaft names); `frame_id` is the
        Temperature header's frame (a driveline clutch's: `<frame_id>/<clutch>`; JointState's
        stays empty). Stamps are the simulated time plus `stamp_offset_ns` (docs/node.md: Time)."""
        self._stamp_offset_ns = stamp_offset_ns
        driveline = params.driveline
        if driveline is None:
            self._clutches = None
            self._temperature_encoder = cdr.TemperatureEncoder(frame_id)
            self._spring_roles = []
        else:
            self._clutches = [(clutch.name, cdr.TemperatureEncoder(f"{frame_id}/{clutch.name}"))
                              for clutch in driveline.clutches]
            # Each spring's topics: [(role, SpringSample field)], as listed.
            self._spring_roles = [[(f"{spring.name}/{topic}", field)
                                   for topic, field in SPRING_TOPICS.items()]
                                  for spring in driveline.springs]
        self._with_actuators = params["joints.publish_actuator"]
        joint_names = shaft_joints(params) + (
            actuator_joints(params) if self._with_actuators else ())
        self._joint_encoder = cdr.JointStateEncoder(joint_names)
        self._with_clock = with_clock
        # Each clutch's actuator model topics: (role, ActuatorSample field) as listed.
        self._actuator_roles = [
            [(actuator_role(prefix, signal), ACTUATOR_SIGNALS[signal])
             for signal in actuator_signals(clutch)] for prefix, clutch in clutch_prefixes(params)]

    def encode(self, sample: Sample | DrivelineSample,
               actuator_speeds_m_s: tuple[float, ...] = (),
               actuators: tuple = ()) -> dict[str, bytes]:
        """Effort is the net torque of the coupling elements on each shaft (clutches, gears,
        planetaries, springs; the single clutch's: -tau_c on the base), a spring's torque
        that on its follower, the temperature in degrees Celsius; the stamp is the sample's
        time, whole nanoseconds. With joints.publish_actuator, each clutch's actuator joint
        follows the shafts: its actuator model's position or the linkage position (m),
        `actuator_speeds_m_s`, applied normal force (N). `actuators`: each clutch's
        ActuatorSample (None for an ideal clutch; a Tick's), as listed."""
        sec, nanosec = split_ns(self._stamp_offset_ns + to_ns(sample.time_s))
        if self._clutches is None:
            clutches, springs = (sample,), ()
            positions = [sample.base_angle_rad, sample.follower_angle_rad]
            velocities = [sample.base_speed_rad_s, sample.follower_speed_rad_s]
            efforts = [-sample.clutch_torque_nm, sample.clutch_torque_nm]
        else:
            clutches, shafts, springs = sample.clutches, sample.shafts, sample.springs
            positions = [s.angle_rad for s in shafts]
            velocities = [s.speed_rad_s for s in shafts]
            efforts = [s.effort_nm for s in shafts]
        if self._with_actuators:
            positions += [clutch.shift_position_m if model is None else model.position_m
                          for clutch, model in zip(clutches, actuators or (None,) * len(clutches),
                                                   strict=True)]
            velocities += actuator_speeds_m_s
            efforts += [clutch.normal_force_n for clutch in clutches]
        states = {"joint_states": self._joint_encoder.encode(sec, nanosec, positions,
                                                             velocities, efforts)}
        if self._clutches is None:
            self._encode_clutch(states, "", sample, self._temperature_encoder, sec, nanosec)
        else:
            for (name, encoder), clutch in zip(self._clutches, sample.clutches, strict=True):
                self._encode_clutch(states, f"{name}/", clutch, encoder, sec, nanosec)
        for roles, actuator in zip(self._actuator_roles, actuators, strict=False):
            for role, field in roles:
                states[role] = cdr.encode_float64(getattr(actuator, field))
        for roles, spring in zip(self._spring_roles, springs, strict=True):
            for role, field in roles:
                states[role] = cdr.encode_float64(getattr(spring, field))
        if self._with_clock:
            states["clock"] = cdr.encode_clock(sec, nanosec)
        return states

    def field_layout(self, role: str, field: str, joint: str = "") -> tuple[int, str]:
        """(byte offset, struct format) of a numeric field in the role's encoded message:
        a Float64's or Bool's `data`, a Temperature's `temperature` (its `variance`
        follows), a JointState's `position`, `velocity` or `effort` of `joint`."""
        if role == "joint_states":
            joint_names = self._joint_encoder.names
            counts = (len(joint_names),) * 3
            first = self._joint_encoder.array_offsets(counts)[JOINT_STATE_FIELDS.index(field)]
            return first + 8 * joint_names.index(joint), "<d"
        owner, _, topic = role.rpartition("/")
        if topic == "temperature":
            encoder = (self._temperature_encoder if self._clutches is None
                       else dict(self._clutches)[owner])
            return encoder.temperature_offset, "<d"
        return len(cdr.HEADER), "<?" if topic in BOOL_TOPICS else "<d"

    @staticmethod
    def value_encoder(role: str):
        """value -> the role's whole message, for a message that is one numeric field (a
        Float64's or Bool's `data`: field_layout's last case); None for the others."""
        topic = role.rpartition("/")[2]
        if role == "joint_states" or topic == "temperature":
            return None
        return cdr.encode_bool if topic in BOOL_TOPICS else cdr.encode_float64

    @staticmethod
    def _encode_clutch(states: dict[str, bytes], prefix: str, clutch, temperature_encoder,
                       sec: int, nanosec: int) -> None:
        """A clutch's topics from a Sample or ClutchSample (the same field names)."""
        for topic, field in FLOAT_TOPICS.items():
            states[prefix + topic] = cdr.encode_float64(getattr(clutch, field))
        for topic, field in BOOL_TOPICS.items():
            states[prefix + topic] = cdr.encode_bool(getattr(clutch, field))
        states[prefix + "temperature"] = temperature_encoder.encode(
            sec, nanosec, temperature_c(clutch), 0.0)
