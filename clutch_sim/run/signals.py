"""The published signals of a sample: one definition for the node's topics, the
recordings and their re-simulation."""

from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.driveline import clutch_prefixes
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
# A driveline's signals: `<shaft>.<what>` per shaft, `<clutch>/<signal>` per clutch,
# `<spring>/<topic>` per spring.
SHAFT_SIGNALS = ("angle", "speed", "effort")
CLUTCH_SIGNALS = ("temperature_c", *FLOAT_TOPICS, *BOOL_TOPICS)
# A spring's topics (std_msgs/Float64): topic name -> the SpringSample field it carries.
SPRING_TOPICS = {"torque": "torque_nm", "twist": "twist_rad"}


# An actuator model's published values (a clutch with one; the CSV's order): signal ->
# ActuatorSample field. The kiss point, kiss pressure and wear are ground truth for tests,
# on the node's own topics (~/truth/...); the pressures are the hydraulic actuator's only.
ACTUATOR_SIGNALS = {"actuator_position": "position_m", "kiss_point": "kiss_point_m",
                    "wear": "wear_m", "actuator_pressure": "pressure_pa",
                    "kiss_pressure": "kiss_pressure_pa"}
TRUTH_SIGNALS = ("kiss_point", "kiss_pressure", "wear")
TRUTH_PREFIX = "truth/"
_HYDRAULIC_SIGNALS = ("actuator_pressure", "kiss_pressure")


def actuator_signals(clutch_params) -> tuple[str, ...]:
    """The actuator model's signals of a clutch (none for the ideal actuator)."""
    command = actuator_command(clutch_params)
    if not command:
        return ()
    hydraulic = clutch_params["actuator.model"] == "hydraulic"
    return tuple(name for name in ACTUATOR_SIGNALS
                 if hydraulic or name not in _HYDRAULIC_SIGNALS)


def actuator_role(prefix: str, signal: str) -> str:
    """The state topic (role) of an actuator signal of the clutch with `prefix` ('' or a
    driveline clutch's `<name>/`): ground truth under `truth/`."""
    return f"{TRUTH_PREFIX}{prefix}{signal}" if signal in TRUTH_SIGNALS else prefix + signal


def signal_names(params) -> tuple[str, ...]:
    """Every published value of the plant by name, as `signals` gives them."""
    driveline = params.driveline
    actuators = tuple(prefix + name for prefix, clutch in clutch_prefixes(params)
                      for name in actuator_signals(clutch))
    if driveline is None:
        return SIGNAL_NAMES + actuators
    return (*(f"{s.name}.{what}" for s in driveline.shafts for what in SHAFT_SIGNALS),
            *(f"{c.name}/{name}" for c in driveline.clutches for name in CLUTCH_SIGNALS),
            *actuators, *spring_roles(driveline))


def spring_roles(driveline) -> tuple[str, ...]:
    """Each spring's topics (and signals), `<spring>/torque` and `<spring>/twist`, as
    listed."""
    return tuple(f"{spring.name}/{topic}" for spring in driveline.springs
                 for topic in SPRING_TOPICS)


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


def actuator_values(actuator, prefix: str = "") -> dict[str, float]:
    """An ActuatorSample's signals (`prefix` as clutch_signals'), the pressures included
    (zero for a servo: actuator_signals says which a clutch publishes)."""
    return {prefix + name: getattr(actuator, field) for name, field in ACTUATOR_SIGNALS.items()}


def signals(sample: Sample | DrivelineSample, shaft_names: list[str] = (),
            clutch_names: list[str] = (), actuators: tuple = (),
            spring_names: list[str] = ()) -> dict[str, float]:
    """Every published value of the sample, booleans as 0.0 / 1.0 (a driveline's by the
    names of its shafts, clutches and springs, as listed), and of the clutches' actuator
    models (`actuators`: a Tick's; a servo's pressures are zero, and not its signals)."""
    if isinstance(sample, DrivelineSample):
        values = {}
        for name, shaft in zip(shaft_names, sample.shafts, strict=True):
            values.update({f"{name}.angle": shaft.angle_rad, f"{name}.speed": shaft.speed_rad_s,
                           f"{name}.effort": shaft.effort_nm})
        for name, clutch in zip(clutch_names, sample.clutches, strict=True):
            values.update(clutch_signals(clutch, f"{name}/"))
        for name, spring in zip(spring_names, sample.springs, strict=True):
            values.update({f"{name}/{topic}": getattr(spring, field)
                           for topic, field in SPRING_TOPICS.items()})
        prefixes = [f"{name}/" for name in clutch_names]
    else:
        values = {"base_angle": sample.base_angle_rad,
                  "follower_angle": sample.follower_angle_rad,
                  "base_speed": sample.base_speed_rad_s,
                  "follower_speed": sample.follower_speed_rad_s, **clutch_signals(sample)}
        prefixes = [""]
    for prefix, actuator in zip(prefixes, actuators, strict=False):
        if actuator is not None:
            values.update(actuator_values(actuator, prefix))
    return values
