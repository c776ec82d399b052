"""Model samples to ROS messages, built once per publish period."""

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.plant import Sample
from clutch_sim.signals import BOOL_TOPICS, FLOAT_TOPICS, temperature_c


def stamp(time_s: float) -> Time:
    """Simulated time as a ROS stamp (exact for any whole number of nanoseconds)."""
    nanoseconds = round(time_s * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def joint_state(sample: Sample, base_name: str, follower_name: str, time: Time) -> JointState:
    """Both shafts; effort is the clutch torque acting on that shaft (-tau_c on the base)."""
    message = JointState()
    message.header.stamp = time
    message.name = [base_name, follower_name]
    message.position = [sample.base_angle_rad, sample.follower_angle_rad]
    message.velocity = [sample.base_speed_rad_s, sample.follower_speed_rad_s]
    message.effort = [-sample.clutch_torque_nm, sample.clutch_torque_nm]
    return message


def temperature(sample: Sample, frame_id: str, time: Time) -> Temperature:
    message = Temperature()
    message.header.stamp = time
    message.header.frame_id = frame_id
    message.temperature = temperature_c(sample)
    message.variance = 0.0
    return message


def state_messages(sample: Sample, joint_names: tuple[str, str], frame_id: str) -> dict:
    """Every state message of one publish period, keyed by relative topic name, all
    stamped with the sample's simulated time."""
    time = stamp(sample.time_s)
    messages = {"joint_states": joint_state(sample, *joint_names, time)}
    for topic, field in FLOAT_TOPICS.items():
        messages[topic] = Float64(data=float(getattr(sample, field)))
    for topic, field in BOOL_TOPICS.items():
        messages[topic] = Bool(data=bool(getattr(sample, field)))
    messages["temperature"] = temperature(sample, frame_id, time)
    return messages


STATE_TYPES = {"joint_states": JointState, **{t: Float64 for t in FLOAT_TOPICS},
               **{t: Bool for t in BOOL_TOPICS}, "temperature": Temperature}
