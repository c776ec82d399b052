"""The plant's state as a test reads it: plain typed values in SI units, temperature in
kelvin, time the simulated time (s). `PlantState` is one published period, `History` every
period received, as numpy arrays with one row per period."""

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np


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
    is 'clutch'), a driveline's `springs` by name."""

    time_s: float
    shafts: Mapping[str, ShaftState]
    clutches: Mapping[str, ClutchState]
    springs: Mapping[str, SpringState] = field(default_factory=dict)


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
