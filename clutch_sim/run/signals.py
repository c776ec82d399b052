"""The published signals of a sample: one definition for the node's topics, the
recordings and their re-simulation."""

from clutch_sim.model.driveline import DrivelineSample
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
# A driveline's signals: `<shaft>.<what>` per shaft, `<clutch>/<signal>` per clutch.
SHAFT_SIGNALS = ("angle", "speed", "effort")
CLUTCH_SIGNALS = ("temperature_c", *FLOAT_TOPICS, *BOOL_TOPICS)


def signal_names(params) -> tuple[str, ...]:
    """Every published value of the plant by name, as `signals` gives them."""
    driveline = params.driveline
    if driveline is None:
        return SIGNAL_NAMES
    return (*(f"{s.name}.{what}" for s in driveline.shafts for what in SHAFT_SIGNALS),
            *(f"{c.name}/{name}" for c in driveline.clutches for name in CLUTCH_SIGNALS))


def temperature_c(sample: Sample) -> float:
    """The clutch temperature as sensor_msgs/Temperature carries it, degrees Celsius."""
    return sample.temperature_k - KELVIN_AT_ZERO_CELSIUS


def clutch_signals(clutch, prefix: str = "") -> dict[str, float]:
    """One clutch's published values from a Sample or a ClutchSample (the same field names);
    `prefix`: a driveline clutch's `<name>/`."""
    values = {prefix + "temperature_c": temperature_c(clutch)}
    values.update({prefix + topic: getattr(clutch, field) for topic, field in FLOAT_TOPICS.items()})
    values.update({prefix + topic: float(getattr(clutch, field))
                   for topic, field in BOOL_TOPICS.items()})
    return values


def signals(sample: Sample | DrivelineSample, shaft_names: list[str] = (),
            clutch_names: list[str] = ()) -> dict[str, float]:
    """Every published value of the sample, booleans as 0.0 / 1.0 (a driveline's by the
    names of its shafts and clutches, as listed)."""
    if isinstance(sample, DrivelineSample):
        values = {}
        for name, shaft in zip(shaft_names, sample.shafts, strict=True):
            values.update({f"{name}.angle": shaft.angle_rad, f"{name}.speed": shaft.speed_rad_s,
                           f"{name}.effort": shaft.effort_nm})
        for name, clutch in zip(clutch_names, sample.clutches, strict=True):
            values.update(clutch_signals(clutch, f"{name}/"))
        return values
    return {"base_angle": sample.base_angle_rad, "follower_angle": sample.follower_angle_rad,
            "base_speed": sample.base_speed_rad_s,
            "follower_speed": sample.follower_speed_rad_s, **clutch_signals(sample)}
