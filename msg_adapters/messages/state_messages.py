"""Model samples to the node's state messages, serialised once as CDR.

The node publishes these bytes as they are (rclpy's `publish` takes serialised bytes and
then skips converting and serialising a message object, which took about half of a tick,
bench/node_tick.py), and the recorder records the same bytes: a tick encodes its states once
for both.
"""

from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.config.parameters import Params
from clutch_sim.model.plant import Sample
from clutch_sim.run.signals import BOOL_TOPICS, FLOAT_TOPICS, temperature_c
from clutch_sim.sim_time import split_ns, to_ns
from msg_adapters.messages import cdr

STATE_TYPES = {"joint_states": JointState, **{t: Float64 for t in FLOAT_TOPICS},
               **{t: Bool for t in BOOL_TOPICS}, "temperature": Temperature}


class StateEncoder:
    """The state messages of one publish period as CDR bytes, keyed by role: the relative
    state topic names of STATE_TYPES, and 'clock' (rosgraph_msgs/Clock) if `with_clock`.
    All carry the sample's simulated stamp."""

    def __init__(self, params: Params, frame_id: str, with_clock: bool = False):
        """Joint names from `params`; `frame_id` is the Temperature header's frame
        (JointState's stays empty)."""
        self._joint_encoder = cdr.JointStateEncoder(
            (params["joints.base_name"], params["joints.follower_name"]))
        self._temperature_encoder = cdr.TemperatureEncoder(frame_id)
        self._with_clock = with_clock

    def encode(self, sample: Sample) -> dict[str, bytes]:
        """Effort is the clutch torque acting on each shaft (-tau_c on the base), the
        temperature in degrees Celsius; the stamp is the sample's time, whole nanoseconds."""
        sec, nanosec = split_ns(to_ns(sample.time_s))
        states = {"joint_states": self._joint_encoder.encode(
            sec, nanosec, (sample.base_angle_rad, sample.follower_angle_rad),
            (sample.base_speed_rad_s, sample.follower_speed_rad_s),
            (-sample.clutch_torque_nm, sample.clutch_torque_nm))}
        for topic, field in FLOAT_TOPICS.items():
            states[topic] = cdr.encode_float64(getattr(sample, field))
        for topic, field in BOOL_TOPICS.items():
            states[topic] = cdr.encode_bool(getattr(sample, field))
        states["temperature"] = self._temperature_encoder.encode(
            sec, nanosec, temperature_c(sample), 0.0)
        if self._with_clock:
            states["clock"] = cdr.encode_clock(sec, nanosec)
        return states
