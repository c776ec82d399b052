"""The controller's own model of a hydraulic clutch actuator, in pressures only.

What the controller believes happens between its pressure command and the normal force:

    valve:    tau_v dp_v/dt = p_cmd(t - t_d) - p_v
    rest:     p_c = p_v while p_v <= p_rest                     (the piston stands)
    fill:     tau_s dp_c/dt = p_v - p_c, p_rest < p_c < p_kiss  (the piston strokes)
    contact:  tau_c dp_c/dt = p_v - p_c, F_n = A (p_c - p_kiss)

p_c is the chamber pressure; while the piston strokes against its return spring it is the
spring's pressure (F0 + k x) / A, so the stroke is a pressure range, from p_rest = F0 / A to
the kiss pressure p_kiss, filled at the rate the feed conductance allows (tau_s = A^2 / (G k)).
Two of these values change over a clutch's life and with its oil and are what the controller
learns (`HydraulicEstimate`): the kiss pressure (wear moves the kiss point out, against a
stiffer spring) and the fill time constant (cold oil flows slower). The rest are the
controller's settings (`HydraulicModelSettings`).

The model integrates the commands actually sent, held piecewise constant, in fixed sub-steps
with exact exponentials per sub-step. It is the controller's: nothing here knows the plant.
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

from clutch_sim.control.settings_checks import check_settings

SUBSTEP_S = 1e-4  # 0.1 ms: a fraction of the fastest lag (5 ms), the plant's own step


@dataclass(frozen=True)
class HydraulicModelSettings:
    """What the controller takes as known of its actuator (defaults: the default plant's
    actuator, config/cone_clutch.yaml). `command_latency_s`: from the measurement a command
    answers to the plant applying it; 1 ms for a realtime plant at 1 kHz (the next tick),
    0 for a triggered one (the command that triggers a period acts over it)."""

    dead_time_s: float = 0.005
    valve_time_constant_s: float = 0.02
    build_up_time_constant_s: float = 0.005
    piston_area_m2: float = 1.0e-3
    rest_pressure_pa: float = 1.0e5  # return spring preload / piston area: 100 N / 1e-3 m^2
    command_latency_s: float = 0.001

    def __post_init__(self):
        check_settings(self, ("valve_time_constant_s", "build_up_time_constant_s",
                              "piston_area_m2"))


@dataclass(frozen=True)
class HydraulicEstimate:
    """What the controller learns (defaults: a new clutch with warm oil)."""

    kiss_pressure_pa: float = 1.3e5  # (100 N + 2e4 N/m x 1.5 mm) / 1e-3 m^2
    fill_time_constant_s: float = 1.0  # A^2 / (G k) = 1e-6 / (5e-11 x 2e4)


@dataclass
class ModelState:
    """The model's pressures at an instant, Pa."""

    valve_pa: float = 0.0
    chamber_pa: float = 0.0


class HydraulicModel:
    """The model of `settings` with the estimate `estimate`: `run` integrates the commands
    sent, (controller time given, Pa) pairs, from an empty actuator at time 0."""

    def __init__(self, settings: HydraulicModelSettings, estimate: HydraulicEstimate):
        self.settings = settings
        self.estimate = estimate
        self._valve_step = math.exp(-SUBSTEP_S / settings.valve_time_constant_s)
        self._fill_step = math.exp(-SUBSTEP_S / estimate.fill_time_constant_s)
        self._contact_step = math.exp(-SUBSTEP_S / settings.build_up_time_constant_s)

    def force_n(self, chamber_pa: float) -> float:
        """The normal force the model gives a chamber pressure."""
        return max(0.0, self.settings.piston_area_m2
                   * (chamber_pa - self.estimate.kiss_pressure_pa))

    def pressure_for_force_pa(self, force_n: float) -> float:
        """The chamber pressure the model needs for a normal force (the inverse map)."""
        return self.estimate.kiss_pressure_pa + max(0.0, force_n) / self.settings.piston_area_m2

    def substep(self, state: ModelState, command_pa: float) -> None:
        """One sub-step on under the valve's (already delayed) input `command_pa`."""
        rest_pa = self.settings.rest_pressure_pa
        kiss_pa = self.estimate.kiss_pressure_pa
        valve_before = state.valve_pa
        state.valve_pa = command_pa + (valve_before - command_pa) * self._valve_step
        if state.chamber_pa <= rest_pa and state.valve_pa <= rest_pa:
            state.chamber_pa = state.valve_pa  # the piston stands: no flow to speak of
            return
        # The chamber lags the sub-step's mean valve pressure (a sub-step is a fiftieth of
        # the fastest lag: close enough).
        valve_pa = 0.5 * (valve_before + state.valve_pa)
        chamber_pa = max(state.chamber_pa, rest_pa)  # the piston moves from rest on
        in_contact = chamber_pa > kiss_pa or (chamber_pa == kiss_pa and valve_pa > kiss_pa)
        if in_contact:
            state.chamber_pa = valve_pa + (chamber_pa - valve_pa) * self._contact_step
            return
        after_pa = valve_pa + (chamber_pa - valve_pa) * self._fill_step
        if after_pa <= kiss_pa:
            # Back at rest (the valve below p_rest), the chamber has the valve's pressure.
            state.chamber_pa = (after_pa if after_pa >= rest_pa
                                else min(state.valve_pa, rest_pa))
            return
        # The piston reaches the pack within the sub-step: the rest of it builds up.
        settings, estimate = self.settings, self.estimate
        fill_s = estimate.fill_time_constant_s * math.log((valve_pa - chamber_pa)
                                                          / (valve_pa - kiss_pa))
        state.chamber_pa = valve_pa + (kiss_pa - valve_pa) * math.exp(
            -(SUBSTEP_S - fill_s) / settings.build_up_time_constant_s)

    def run(self, commands: list[tuple[float, float]],
            sample_times_s: list[float]) -> list["Interval"]:
        """What the model gives over each interval between `sample_times_s` (ascending; the
        first interval from time 0) under `commands`: (controller time it is given at, Pa),
        ascending in time. The actuator is empty at time 0, the command 0 before the first;
        each command reaches the valve after the latency and the dead time."""
        delay_s = self.settings.dead_time_s + self.settings.command_latency_s
        kiss_pa, area_m2 = self.estimate.kiss_pressure_pa, self.settings.piston_area_m2
        # When each command reaches the valve, in sub-steps (fractional: a command that
        # changes within a sub-step acts there with its share of it).
        arrivals = [((time_s + delay_s) / SUBSTEP_S, pressure_pa)
                    for time_s, pressure_pa in commands]
        state = ModelState()
        intervals, next_arrival, command_pa, step = [], 0, 0.0, 0
        for end_s in sample_times_s:
            steps = max(0, round(end_s / SUBSTEP_S) - step)
            chamber_sum_pa = contact_sum_pa = 0.0
            for _ in range(steps):
                step_end = step + 1
                if next_arrival < len(arrivals) and arrivals[next_arrival][0] < step_end:
                    mean_pa, since = 0.0, float(step)
                    while next_arrival < len(arrivals) and arrivals[next_arrival][0] < step_end:
                        at, pressure_pa = arrivals[next_arrival]
                        at = max(at, since)
                        mean_pa += command_pa * (at - since)
                        command_pa, since = pressure_pa, at
                        next_arrival += 1
                    mean_pa += command_pa * (step_end - since)
                else:
                    mean_pa = command_pa
                # The contact feels each sub-step the force it starts with (a pack's
                # response lags its pressure; a stepped plant holds the force over a step).
                chamber_sum_pa += state.chamber_pa
                if state.chamber_pa > kiss_pa:
                    contact_sum_pa += state.chamber_pa - kiss_pa
                self.substep(state, mean_pa)
                step = step_end
            if steps:
                intervals.append(Interval(end_s, state.chamber_pa, chamber_sum_pa / steps,
                                          area_m2 * contact_sum_pa / steps))
            else:
                intervals.append(Interval(end_s, state.chamber_pa, state.chamber_pa,
                                          self.force_n(state.chamber_pa)))
        return intervals


class Interval(NamedTuple):
    """The model over one interval, ending at `end_s`."""

    end_s: float
    chamber_pa: float  # at its end
    mean_chamber_pa: float
    mean_force_n: float
