"""The published signals of a sample: one definition for the node's topics, the
recordings and their re-simulation."""

from clutch_sim.model.plant import Sample

KELVIN_AT_ZERO_CELSIUS = 273.15

# Scalar topics: topic name -> the Sample field it carries
FLOAT_TOPICS = {
    "clutch_torque": "clutch_torque_nm",
    "slip": "slip_rad_s",
    "applied_normal_force": "normal_force_n",
    "power": "power_w",
    "shift_position": "shift_position_m",
}
BOOL_TOPICS = {"locked": "locked", "engaged": "engaged", "faulted": "faulted"}
JOINT_SIGNALS = ("base_angle", "follower_angle", "base_speed", "follower_speed")
SIGNAL_NAMES = (*JOINT_SIGNALS, "temperature_c", *FLOAT_TOPICS, *BOOL_TOPICS)


def temperature_c(sample: Sample) -> float:
    """The clutch temperature as sensor_msgs/Temperature carries it, degrees Celsius."""
    return sample.temperature_k - KELVIN_AT_ZERO_CELSIUS


def signals(sample: Sample) -> dict[str, float]:
    """Every published value of the sample, booleans as 0.0 / 1.0."""
    values = {"base_angle": sample.base_angle_rad, "follower_angle": sample.follower_angle_rad,
              "base_speed": sample.base_speed_rad_s,
              "follower_speed": sample.follower_speed_rad_s,
              "temperature_c": temperature_c(sample)}
    values.update({topic: getattr(sample, field) for topic, field in FLOAT_TOPICS.items()})
    values.update({topic: float(getattr(sample, field)) for topic, field in BOOL_TOPICS.items()})
    return values
