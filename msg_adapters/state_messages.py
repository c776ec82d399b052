"""Model samples to the node's state messages."""

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.plant import Sample
from clutch_sim.signals import BOOL_TOPICS, FLOAT_TOPICS, temperature_c

STATE_TYPES = {"joint_states": JointState, **{t: Float64 for t in FLOAT_TOPICS},
               **{t: Bool for t in BOOL_TOPICS}, "temperature": Temperature}


def stamp(time_s: float) -> Time:
    """Simulated time as a ROS stamp (exact for any whole number of nanoseconds)."""
    nanoseconds = round(time_s * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class StateMessages:
    """The state messages of one publish period, keyed by relative topic name. The messages
    are built once and updated in place for every sample (publishing serialises them at
    once), which keeps a 1 kHz tick cheap. All carry the sample's simulated stamp."""

    def __init__(self, joint_names: tuple[str, str], frame_id: str):
        self.messages = {topic: kind() for topic, kind in STATE_TYPES.items()}
        self.messages["joint_states"].name = list(joint_names)
        self.messages["temperature"].header.frame_id = frame_id

    def update(self, sample: Sample) -> dict:
        """Fill the messages from `sample`; effort is the clutch torque acting on each shaft
        (-tau_c on the base), the temperature in degrees Celsius."""
        messages, time = self.messages, stamp(sample.time_s)
        joints = messages["joint_states"]
        joints.header.stamp = time
        joints.position = [sample.base_angle_rad, sample.follower_angle_rad]
        joints.velocity = [sample.base_speed_rad_s, sample.follower_speed_rad_s]
        joints.effort = [-sample.clutch_torque_nm, sample.clutch_torque_nm]
        for topic, field in FLOAT_TOPICS.items():
            messages[topic].data = float(getattr(sample, field))
        for topic, field in BOOL_TOPICS.items():
            messages[topic].data = bool(getattr(sample, field))
        temperature = messages["temperature"]
        temperature.header.stamp = time
        temperature.temperature = temperature_c(sample)
        return messages
