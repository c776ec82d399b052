"""The controller's own model of an electromechanical clutch actuator: a travel servo and the
cushion spring's force curve.

    servo:  each sub-step  x += clamp((x_cmd(t - t_d) - x)(1 - exp(-h / tau_a)), +-v_max h)
    force:  F_n = f(x - wear), the curve f linear between its points, zero below the first
            travel (the kiss point of a new clutch; wear moves it out by as much)

What the controller learns (`ServoEstimate`) is the wear, i.e. where the kiss point is; the
servo and the curve of a new clutch are its settings (`ServoModelSettings`). The model
integrates the travel commands actually sent, held piecewise constant, in fixed sub-steps.
It is the controller's: nothing here knows the plant.
"""

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import NamedTuple

from clutch_sim.control.settings_checks import check_settings

SUBSTEP_S = 1e-4  # 0.1 ms: a hundredth of the servo's lag, the plant's own step


@dataclass(frozen=True)
class ServoModelSettings:
    """What the controller takes as known of its actuator (defaults: the default plant's,
    config/cone_clutch.yaml). `command_latency_s` as for the hydraulic model."""

    dead_time_s: float = 0.005
    servo_time_constant_s: float = 0.01
    max_speed_m_s: float = 0.1
    travel_vector_m: tuple[float, ...] = (0.002, 0.003, 0.004, 0.005, 0.006)
    force_vector_n: tuple[float, ...] = (0.0, 400.0, 1100.0, 2000.0, 3000.0)
    command_latency_s: float = 0.001

    def __post_init__(self):
        check_settings(self, ("servo_time_constant_s", "max_speed_m_s"),
                       names=("dead_time_s", "servo_time_constant_s", "max_speed_m_s",
                              "command_latency_s"))
        travels, forces = self.travel_vector_m, self.force_vector_n
        if len(travels) < 2 or len(travels) != len(forces):
            raise ValueError("travel_vector_m and force_vector_n: at least two points, as "
                             "many of each")
        if any(b <= a for a, b in zip(travels, travels[1:], strict=False)):
            raise ValueError(f"travel_vector_m = {travels}: must be strictly increasing")
        if forces[0] != 0.0 or any(b <= a for a, b in zip(forces, forces[1:], strict=False)):
            raise ValueError(f"force_vector_n = {forces}: must start at 0 and increase")


@dataclass(frozen=True)
class ServoEstimate:
    """What the controller learns (default: a new clutch)."""

    wear_m: float = 0.0


class ServoInterval(NamedTuple):
    """The model over one interval, ending at `end_s`."""

    end_s: float
    travel_m: float  # at its end
    mean_force_n: float


class ServoModel:
    """The model of `settings` with the estimate `estimate`."""

    def __init__(self, settings: ServoModelSettings, estimate: ServoEstimate):
        self.settings = settings
        self.estimate = estimate
        self._lag = -math.expm1(-SUBSTEP_S / settings.servo_time_constant_s)
        self._max_move_m = settings.max_speed_m_s * SUBSTEP_S

    @property
    def kiss_point_m(self) -> float:
        return self.settings.travel_vector_m[0] + self.estimate.wear_m

    def force_n(self, travel_m: float) -> float:
        """The force curve at a travel, shifted out by the wear; 0 before the kiss point."""
        travels, forces = self.settings.travel_vector_m, self.settings.force_vector_n
        x = travel_m - self.estimate.wear_m
        if x <= travels[0]:
            return 0.0
        if x >= travels[-1]:
            return forces[-1]
        i = bisect_right(travels, x) - 1
        share = (x - travels[i]) / (travels[i + 1] - travels[i])
        return forces[i] + share * (forces[i + 1] - forces[i])

    def travel_for_force_m(self, force_n: float) -> float:
        """The travel the curve needs for a force (the inverse; the kiss point for 0)."""
        travels, forces = self.settings.travel_vector_m, self.settings.force_vector_n
        force_n = min(max(0.0, force_n), forces[-1])
        i = min(bisect_right(forces, force_n) - 1, len(forces) - 2)
        share = (force_n - forces[i]) / (forces[i + 1] - forces[i])
        return travels[i] + share * (travels[i + 1] - travels[i]) + self.estimate.wear_m

    def run(self, commands: list[tuple[float, float]],
            sample_times_s: list[float]) -> list[ServoInterval]:
        """The model over each interval between `sample_times_s` (ascending; the first from
        time 0) under `commands`: (controller time it is given at, m), ascending in time. The
        servo starts retracted at time 0, the command 0 before the first; each command
        reaches the servo after the latency and the dead time (to a sub-step)."""
        delay_s = self.settings.dead_time_s + self.settings.command_latency_s
        arrivals = [(round((time_s + delay_s) / SUBSTEP_S), travel_m)
                    for time_s, travel_m in commands]
        travel_m, command_m, next_arrival, step = 0.0, 0.0, 0, 0
        intervals = []
        for end_s in sample_times_s:
            steps = max(0, round(end_s / SUBSTEP_S) - step)
            force_sum_n = 0.0
            for _ in range(steps):
                while next_arrival < len(arrivals) and arrivals[next_arrival][0] <= step:
                    command_m = arrivals[next_arrival][1]
                    next_arrival += 1
                # The contact feels each sub-step the force it starts with (as a stepped
                # plant holds it over a step).
                force_sum_n += self.force_n(travel_m)
                move_m = (command_m - travel_m) * self._lag
                travel_m += min(self._max_move_m, max(-self._max_move_m, move_m))
                step += 1
            mean_n = force_sum_n / steps if steps else self.force_n(travel_m)
            intervals.append(ServoInterval(end_s, travel_m, mean_n))
        return intervals
