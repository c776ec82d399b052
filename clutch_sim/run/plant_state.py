"""The plant's state as a controller and a test read it: plain typed values in SI units,
temperature in kelvin, time the simulated time (s). `PlantState` is one published period,
`History` every period received, as numpy arrays with one row per period.

`PlantStateBuilder` makes a headless tick's PlantState, float for float the one the test
kit decodes from the node's messages of that tick (msg_adapters/messages/state_messages.py
encodes them): stamps in whole nanoseconds, the temperature through the Celsius the
Temperature message carries, each value as its message holds it.
"""

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.joints import shaft_joints
from clutch_sim.config.parameters import Params
from clutch_sim.run.session import Tick
from clutch_sim.run.signals import (
    ACTUATOR_SIGNALS,
    BOOL_TOPICS,
    FLOAT_TOPICS,
    KELVIN_AT_ZERO_CELSIUS,
    actuator_signals,
    temperature_c,
)
from clutch_sim.sim_time import to_ns, to_s

SINGLE_CLUTCH = "clutch"  # the key of a single clutch's values in `clutches`
# A clutch's state topic (as the node names it) -> its ClutchState field.
CLUTCH_FIELDS = {"slip": "slip_rad_s", "clutch_torque": "torque_nm",
                 "applied_normal_force": "applied_normal_force_n", "power": "power_w",
                 "temperature": "temperature_k", "shift_position": "shift_position_m",
                 "locked": "locked", "engaged": "engaged", "faulted": "faulted",
                 "actuator_position": "actuator_position_m",
                 "actuator_pressure": "actuator_pressure_pa",
                 "kiss_point": "truth_kiss_point_m", "kiss_pressure": "truth_kiss_pressure_pa",
                 "wear": "truth_wear_m"}


@dataclass(frozen=True)
class ShaftState:
    angle_rad: float
    speed_rad_s: float
    effort_nm: float  # the net torque of the clutches, gears, planetaries and springs on it


@dataclass(frozen=True)
class ClutchState:
    slip_rad_s: float  # follower speed - base speed
    torque_nm: float  # on the follower
    applied_normal_force_n: float  # after the threshold
    power_w: float  # friction power
    temperature_k: float
    shift_position_m: float
    locked: bool
    engaged: bool
    faulted: bool
    # An actuator model's (None for an ideal clutch; the pressures: hydraulic only), and its
    # ground truth, which a controller must find for itself: for tests only.
    actuator_position_m: float | None = None  # piston stroke or servo travel
    actuator_pressure_pa: float | None = None  # chamber pressure
    truth_kiss_point_m: float | None = None
    truth_kiss_pressure_pa: float | None = None
    truth_wear_m: float | None = None


@dataclass(frozen=True)
class SpringState:
    torque_nm: float  # on the follower: positive when the base drives it forward
    twist_rad: float  # follower angle - base angle + initial twist


@dataclass(frozen=True)
class ShaftHistory:
    angle_rad: np.ndarray
    speed_rad_s: np.ndarray
    effort_nm: np.ndarray


@dataclass(frozen=True)
class ClutchHistory:
    slip_rad_s: np.ndarray
    torque_nm: np.ndarray
    applied_normal_force_n: np.ndarray
    power_w: np.ndarray
    temperature_k: np.ndarray
    shift_position_m: np.ndarray
    locked: np.ndarray  # bool
    engaged: np.ndarray
    faulted: np.ndarray
    actuator_position_m: np.ndarray | None = None  # as ClutchState's
    actuator_pressure_pa: np.ndarray | None = None
    truth_kiss_point_m: np.ndarray | None = None
    truth_kiss_pressure_pa: np.ndarray | None = None
    truth_wear_m: np.ndarray | None = None


@dataclass(frozen=True)
class SpringHistory:
    torque_nm: np.ndarray
    twist_rad: np.ndarray


class SingleClutchView:
    """Shortcuts for a plant of one clutch between two shafts (base, then follower, as
    joint_states lists them); a driveline's values are in `shafts` and `clutches`."""

    shafts: Mapping[str, ShaftState | ShaftHistory]
    clutches: Mapping[str, ClutchState | ClutchHistory]

    @property
    def clutch(self) -> ClutchState | ClutchHistory:
        if len(self.clutches) != 1:
            raise AttributeError(f"this plant has the clutches {', '.join(self.clutches)}: "
                                 "use clutches[name]")
        return next(iter(self.clutches.values()))

    @property
    def base(self) -> ShaftState | ShaftHistory:
        return self._shaft(0)

    @property
    def follower(self) -> ShaftState | ShaftHistory:
        return self._shaft(1)

    def _shaft(self, index: int):
        if len(self.shafts) != 2 or len(self.clutches) != 1:
            raise AttributeError(f"this plant has the shafts {', '.join(self.shafts)}: use "
                                 "shafts[name]")
        return list(self.shafts.values())[index]

    base_angle_rad = property(lambda self: self.base.angle_rad)
    base_speed_rad_s = property(lambda self: self.base.speed_rad_s)
    follower_angle_rad = property(lambda self: self.follower.angle_rad)
    follower_speed_rad_s = property(lambda self: self.follower.speed_rad_s)
    slip_rad_s = property(lambda self: self.clutch.slip_rad_s)
    clutch_torque_nm = property(lambda self: self.clutch.torque_nm)
    applied_normal_force_n = property(lambda self: self.clutch.applied_normal_force_n)
    power_w = property(lambda self: self.clutch.power_w)
    temperature_k = property(lambda self: self.clutch.temperature_k)
    shift_position_m = property(lambda self: self.clutch.shift_position_m)
    locked = property(lambda self: self.clutch.locked)
    engaged = property(lambda self: self.clutch.engaged)
    faulted = property(lambda self: self.clutch.faulted)
    actuator_position_m = property(lambda self: self.clutch.actuator_position_m)
    actuator_pressure_pa = property(lambda self: self.clutch.actuator_pressure_pa)
    truth_kiss_point_m = property(lambda self: self.clutch.truth_kiss_point_m)
    truth_kiss_pressure_pa = property(lambda self: self.clutch.truth_kiss_pressure_pa)
    truth_wear_m = property(lambda self: self.clutch.truth_wear_m)


@dataclass(frozen=True, eq=True)
class PlantState(SingleClutchView):
    """One published period. `shafts` by joint name, `clutches` by name (a single clutch's
    is 'clutch'), a driveline's `springs` by name. `stamp_ns`: the messages' stamp, whole
    nanoseconds (`time_s` is it in seconds); a controller counting time should count it."""

    time_s: float
    shafts: Mapping[str, ShaftState]
    clutches: Mapping[str, ClutchState]
    springs: Mapping[str, SpringState] = field(default_factory=dict)
    stamp_ns: int = field(kw_only=True)
    # The exact value of each impaired field, by impairment name (docs/impairments.md); the
    # values above are as received.
    truth: Mapping[str, float] = field(default_factory=dict, kw_only=True)
    # The state topics (roles: `joint_states`, `c1/clutch_torque`) whose message this period
    # dropped: their values are the last ones received.
    dropped: frozenset[str] = field(default_factory=frozenset, kw_only=True)


@dataclass(frozen=True, eq=False)
class History(SingleClutchView):
    """Every period received, in order: `time_s[i]` is the time of row i of every array.
    `missed_periods`: periods published between the first row and the last that have no row
    (a message of theirs never arrived; docs/node.md: Triggered lockstep)."""

    time_s: np.ndarray
    shafts: Mapping[str, ShaftHistory]
    clutches: Mapping[str, ClutchHistory]
    springs: Mapping[str, SpringHistory] = field(default_factory=dict)
    missed_periods: int = 0

    def __len__(self) -> int:
        return len(self.time_s)


def kelvin(celsius: float) -> float:
    """A temperature as sensor_msgs/Temperature carries it (degrees Celsius), in kelvin."""
    return celsius + KELVIN_AT_ZERO_CELSIUS


class PlantStateBuilder:
    """The PlantState of each tick of one plant (`params`: the run's), as the test kit would
    decode the node's messages of that tick."""

    def __init__(self, params: Params):
        driveline = params.driveline
        self._driveline = driveline is not None
        self.shaft_names = shaft_joints(params)
        self.clutch_names = ((SINGLE_CLUTCH,) if driveline is None
                             else tuple(clutch.name for clutch in driveline.clutches))
        self.spring_names = () if driveline is None else tuple(s.name for s in driveline.springs)
        # Each clutch's actuator model values it publishes: (ClutchState field, ActuatorSample
        # field); none for an ideal clutch, whose ClutchState keeps None there.
        self._actuator_fields = [
            [(CLUTCH_FIELDS[signal], ACTUATOR_SIGNALS[signal])
             for signal in actuator_signals(clutch)] for _, clutch in clutch_prefixes(params)]

    def state(self, tick: Tick) -> PlantState:
        sample = tick.sample
        stamp_ns = to_ns(sample.time_s)
        if self._driveline:
            shafts = {name: ShaftState(shaft.angle_rad, shaft.speed_rad_s, shaft.effort_nm)
                      for name, shaft in zip(self.shaft_names, sample.shafts, strict=True)}
            clutch_samples, springs = sample.clutches, {
                name: SpringState(spring.torque_nm, spring.twist_rad)
                for name, spring in zip(self.spring_names, sample.springs, strict=True)}
        else:  # the single clutch: its torque on the follower, the opposite on the base
            base, follower = self.shaft_names
            shafts = {base: ShaftState(sample.base_angle_rad, sample.base_speed_rad_s,
                                       -sample.clutch_torque_nm),
                      follower: ShaftState(sample.follower_angle_rad,
                                           sample.follower_speed_rad_s, sample.clutch_torque_nm)}
            clutch_samples, springs = (sample,), {}
        actuators = tick.actuators or (None,) * len(clutch_samples)
        clutches = {name: _clutch_state(clutch, actuator, fields)
                    for name, clutch, actuator, fields in zip(
                        self.clutch_names, clutch_samples, actuators, self._actuator_fields,
                        strict=True)}
        return PlantState(to_s(stamp_ns), shafts, clutches, springs, stamp_ns=stamp_ns)


def _clutch_state(clutch, actuator, actuator_fields) -> ClutchState:
    """A clutch's state from its Sample or ClutchSample (the same field names) and its
    ActuatorSample, each value as its topic carries it."""
    values = {CLUTCH_FIELDS[topic]: getattr(clutch, field) for topic, field in FLOAT_TOPICS.items()}
    values.update({CLUTCH_FIELDS[topic]: bool(getattr(clutch, field))
                   for topic, field in BOOL_TOPICS.items()})
    values["temperature_k"] = kelvin(temperature_c(clutch))
    values.update({state_field: getattr(actuator, field)
                   for state_field, field in actuator_fields})
    return ClutchState(**values)
