"""Engagement through a hydraulic actuator: fill, hold at the kiss point, then the slip profile.

The force law of engagement.py asks for a normal force; here a pressure command has to make
it, through a valve (a dead time and a lag), a piston that first strokes to the kiss point
and only then presses the clutch. The controller works through its own model of that
(hydraulic_model: its settings, and an estimate of the kiss pressure and of the fill time
constant that it learns), from the engagement request on (its first measurement, time 0):

1. fill   a pulse at `fill_pressure_pa` (8 bar), as long as the model needs to bring the
          piston to the kiss point exactly at `fill_time_s` once the pulse has ended and
          the valve has come down to the hold; if that would take longer than the valve
          can settle in (`longest_pulse_s`), the pulse keeps that length and its pressure
          rises instead, up to `max_pressure_pa`;
2. hold   the kiss pressure estimate plus the force law's contact force, until fill_time_s;
3. torque the force law of engagement.EngagementController (a quintic slip profile from the
          slip then measured, feedforward plus PI), each force F commanded as the pressure
          p = p_kiss + F / A of the estimate; its feedforward looks further ahead by the
          actuator's dead time and lags. At the lock (or the profile's end) it ramps to
          the holding force and stays there;
4. learn  at that point the controller compares the first torque it measured (the slip's
          deceleration departing from the free-running one) with the one its model
          expected for the commands it sent, and updates its estimate (kiss_point.learn).

`arm()` re-arms for a new engagement from the next measurement, keeping the estimate;
`release()` opens the clutch (0 Pa) until then. Plain Python; knows nothing of the plant.
ActuatorEngagements holds what this shares with the electromechanical controller
(electromechanical_engagement).
"""

import math
from dataclasses import dataclass, fields, replace

from clutch_sim.control.engagement import EngagementController, EngagementSettings
from clutch_sim.control.hydraulic_model import (
    HydraulicEstimate,
    HydraulicModel,
    HydraulicModelSettings,
)
from clutch_sim.control.kiss_point import EngagementRecord, LearningSettings, Lesson, learn

BISECTIONS = 50  # of the pulse's length or pressure
SETTLING_LAGS = 2.0  # valve time constants between the pulse's end and the planned kiss

# The force law behind an actuator: a command now reaches the clutch some 30 ms later (dead
# time, valve and build-up lags), which the feedforward inverts but the feedback cannot. The
# slip loop's crossover comes down from 137 to 27 1/s (Kp c / J_red), where those 30 ms cost
# 47 degrees of phase. The integral corner comes down to 1 rad/s: the fill's end may leave
# the slip a little ahead of the profile, and a stronger integral would pay that back late
# in the profile, delaying the lock.
ACTUATOR_FORCE_SETTINGS = EngagementSettings(slip_gain_n_s_rad=20.0,
                                             slip_integral_gain_n_rad=20.0)

ARMED, FILL, HOLD, TORQUE, HOLDING, RELEASED = ("armed", "fill", "hold", "torque", "holding",
                                                "released")


@dataclass(frozen=True)
class FillSettings:
    """The fill and the calibration the controller starts from (a new clutch, warm oil)."""

    fill_pressure_pa: float = 8.0e5
    fill_time_s: float = 0.1  # from the engagement request to the planned kiss
    max_pressure_pa: float = 3.0e6  # the plant's actuator.hydraulic.max_pressure
    kiss_pressure_pa: float = HydraulicEstimate.kiss_pressure_pa
    fill_time_constant_s: float = HydraulicEstimate.fill_time_constant_s

    def __post_init__(self):
        for item in fields(self):
            value = getattr(self, item.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{item.name} = {value}: must be finite and > 0")
        if self.fill_pressure_pa > self.max_pressure_pa:
            raise ValueError(f"fill_pressure_pa = {self.fill_pressure_pa}: must be at most "
                             f"max_pressure_pa ({self.max_pressure_pa})")

    def initial_estimate(self) -> HydraulicEstimate:
        return HydraulicEstimate(self.kiss_pressure_pa, self.fill_time_constant_s)


@dataclass(frozen=True)
class FillPlan:
    """A pulse of `pressure_pa` over [0, pulse_s), then `hold_pa`; the model's kiss at
    kiss_time_s."""

    pressure_pa: float
    pulse_s: float
    hold_pa: float
    kiss_time_s: float


def longest_pulse_s(fill: FillSettings, model: HydraulicModelSettings) -> float:
    """The longest pulse whose end leaves the valve SETTLING_LAGS time constants to come
    down to the hold before the planned kiss: a pulse reaching the pack at full pressure
    would clamp it hard."""
    return max(0.0, fill.fill_time_s - model.dead_time_s - model.command_latency_s
               - SETTLING_LAGS * model.valve_time_constant_s)


def plan_fill(fill: FillSettings, model_settings: HydraulicModelSettings,
              estimate: HydraulicEstimate, contact_force_n: float) -> FillPlan:
    """The pulse that brings the model's chamber to the kiss pressure at fill_time_s: at the
    fill pressure, as long as needed up to longest_pulse_s; beyond, that long and at a higher
    pressure; at the maximum pressure, longer still if it must (up to the kiss itself)."""
    model = HydraulicModel(model_settings, estimate)
    kiss_time_s = fill.fill_time_s
    hold_pa = model.pressure_for_force_pa(contact_force_n)

    def reaches(pressure_pa: float, pulse_s: float) -> bool:
        commands = [(0.0, pressure_pa), (pulse_s, hold_pa)]
        return model.run(commands, [kiss_time_s])[-1].chamber_pa >= estimate.kiss_pressure_pa

    longest_s = longest_pulse_s(fill, model_settings)
    low_pa, high_pa = fill.fill_pressure_pa, fill.max_pressure_pa
    if reaches(low_pa, longest_s):
        pulse_s = _bisect(lambda s: reaches(low_pa, s), 0.0, longest_s)
        return FillPlan(low_pa, pulse_s, hold_pa, kiss_time_s)
    if reaches(high_pa, longest_s):
        pressure_pa = _bisect(lambda p: reaches(p, longest_s), low_pa, high_pa)
        return FillPlan(pressure_pa, longest_s, hold_pa, kiss_time_s)
    # Even the maximum pressure needs longer: the pulse runs on, to the kiss if it must.
    pulse_s = _bisect(lambda s: reaches(high_pa, s), longest_s, kiss_time_s)
    return FillPlan(high_pa, pulse_s, hold_pa, kiss_time_s)


def _bisect(holds, low: float, high: float) -> float:
    """The smallest value in [low, high] for which the monotone `holds` is true (high if it
    holds nowhere below)."""
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        if holds(middle):
            high = middle
        else:
            low = middle
    return high


class TorqueLaw(EngagementController):
    """The force law of engagement.py with its feedforward through the actuator's lags. The
    force reaches the clutch through the valve's and the build-up's first-order lags in
    series, so the feedforward that makes the clutch feel F_ff(t) is
    F_ff + (tau_v + tau_c) F_ff' + tau_v tau_c F_ff'' (the inverse of the two lags; F_ff is
    the profile's slip rate scaled, smooth enough for it), taken at the time the command
    reaches the valve (feedforward_lead_s, which then includes the dead time)."""

    def __init__(self, settings: EngagementSettings, model: HydraulicModelSettings):
        super().__init__(settings)
        self._lag_sum_s = model.valve_time_constant_s + model.build_up_time_constant_s
        self._lag_product_s2 = model.valve_time_constant_s * model.build_up_time_constant_s

    def feedforward_n(self, clock_s: float) -> float:
        settings, profile = self.settings, self.profile
        time_s = clock_s + settings.feedforward_lead_s
        newton_per_rate = settings.reduced_inertia_kg_m2 / settings.torque_per_force_m
        slip_rate_rad_s2 = (profile.slip_rate_rad_s2(time_s)
                            + self._lag_sum_s * profile.slip_acceleration_rad_s3(time_s)
                            + self._lag_product_s2 * profile.slip_jerk_rad_s4(time_s))
        return -self._direction * slip_rate_rad_s2 * newton_per_rate


class ActuatorEngagements:
    """Engagements through an actuator, learning its estimate from each: what the hydraulic
    and the electromechanical controllers share. Armed at construction: the first
    measurement starts the first engagement. Not thread safe.

    A subclass plans the fill (`_plan`, a plan with its `kiss_time_s`), commands it
    (`_fill_command`), maps the force law's force to its command (`_command_for_force`),
    makes the torque phase's law (`_torque_law`) and learns (`_lesson`)."""

    max_command: float  # the largest command the actuator takes

    def __init__(self, force: EngagementSettings, learning: LearningSettings | None,
                 estimate):
        self.force_settings = force
        self.learning_settings = learning or LearningSettings()
        self.estimate = estimate
        self.lessons: list[Lesson] = []  # one per finished engagement, oldest first
        self.engagements = 0  # started so far
        self._learning_due = False  # the last engagement has reached its hold unlearnt
        self.phase = ARMED
        self.plan = None
        self.torque_law: EngagementController | None = None  # from the planned kiss on
        self.record = EngagementRecord()
        self._origin_s = 0.0
        self._stamp_s: float | None = None  # the latest measurement's
        self._period_s = 0.0  # the plant's publish period as measured (0: not known yet)

    def arm(self) -> None:
        """A new engagement from the next measurement, with the estimate learnt so far."""
        self.phase = ARMED

    def release(self) -> None:
        """Open the clutch: command 0 from the next measurement until arm()."""
        self.phase = RELEASED

    def command(self, time_s: float, base_speed_rad_s: float,
                follower_speed_rad_s: float) -> float:
        """The actuator command for the state measured at `time_s` (a stamp)."""
        # The plant's period, from consecutive measurements; a longer gap than max_gap_s is
        # the loop pausing (an idle controller, a stall), not a period.
        if self._stamp_s is not None and 0.0 < time_s - self._stamp_s <= (
                self.force_settings.max_gap_s):
            self._period_s = time_s - self._stamp_s
        self._stamp_s = time_s
        self.learn_pending()
        if self.phase == RELEASED:
            return 0.0
        slip_rad_s = follower_speed_rad_s - base_speed_rad_s
        if self.phase == ARMED:
            self._start(time_s)
        # In whole nanoseconds, as stamps are: a float residue of the subtraction would move
        # a state at a phase's boundary to either side of it, run to run.
        clock_s = round(time_s - self._origin_s, 9)
        if clock_s < self.plan.kiss_time_s:
            command, self.phase = self._fill_command(clock_s)
        else:
            if self.torque_law is None:
                self.torque_law = self._torque_law()
            law = self.torque_law
            command = self._command_for_force(
                law.command_n(clock_s, base_speed_rad_s, follower_speed_rad_s))
            if law.holding and self.phase != HOLDING:
                self.phase = HOLDING
                self._learning_due = True
            elif not law.holding:
                self.phase = TORQUE
        command = min(self.max_command, max(0.0, command))
        if self.phase != HOLDING:
            self.record.times_s.append(clock_s)
            self.record.slips_rad_s.append(slip_rad_s)
            self.record.commands.append((clock_s, command))
        return command

    def learn_pending(self) -> Lesson | None:
        """Learn from the engagement that has just reached its hold, if not done yet (the
        next measurement does it otherwise): a caller that must answer promptly sends the
        hold's first command, then calls this (it runs the model some hundred times)."""
        if not self._learning_due:
            return None
        self._learning_due = False
        lesson = self._lesson(self.record)
        self.estimate = lesson.estimate
        self.lessons.append(lesson)
        return lesson

    def _start(self, time_s: float) -> None:
        self._origin_s = time_s
        self.plan = self._plan()
        self.torque_law = None
        self.record = EngagementRecord()
        self.engagements += 1

    def _plan(self):
        raise NotImplementedError

    def _fill_command(self, clock_s: float) -> tuple[float, str]:
        """The command before the planned kiss, and the phase it is in."""
        raise NotImplementedError

    def _command_for_force(self, force_n: float) -> float:
        raise NotImplementedError

    def _torque_law(self) -> EngagementController:
        raise NotImplementedError

    def _lesson(self, record: EngagementRecord) -> Lesson:
        raise NotImplementedError

    def plan_text(self) -> str:
        """The current engagement's plan, for a log line."""
        raise NotImplementedError

    def lesson_text(self, lesson: Lesson) -> str:
        """What a lesson found, for a log line."""
        return (f"first torque at {_ms(lesson.measured_first_torque_s)}, expected at "
                f"{_ms(lesson.expected_first_torque_s)}; {self.estimate_text(lesson.estimate)}")

    def estimate_text(self, estimate) -> str:
        raise NotImplementedError


class HydraulicEngagementController(ActuatorEngagements):
    """Engagements through a hydraulic actuator (the module's docstring): pressure commands,
    Pa."""

    def __init__(self, force: EngagementSettings | None = None,
                 fill: FillSettings | None = None,
                 model: HydraulicModelSettings | None = None,
                 learning: LearningSettings | None = None):
        self.fill_settings = fill or FillSettings()
        self.model_settings = model or HydraulicModelSettings()
        self.max_command = self.fill_settings.max_pressure_pa
        super().__init__(force or ACTUATOR_FORCE_SETTINGS, learning,
                         self.fill_settings.initial_estimate())
        # The force law's feedforward looks further ahead by the actuator's dead time.
        self._torque_settings = replace(
            self.force_settings, feedforward_lead_s=self.force_settings.feedforward_lead_s
            + self.model_settings.dead_time_s)

    def _plan(self) -> FillPlan:
        return plan_fill(self.fill_settings, self.model_settings, self.estimate,
                         self.force_settings.contact_force_n)

    def _fill_command(self, clock_s: float) -> tuple[float, str]:
        """The pulse, then the hold; the period the pulse ends in gets their mean over it
        (the valve's lag averages a period's command), so the pulse's length need not be a
        whole number of periods."""
        plan, period_s = self.plan, self._period_s
        if clock_s + period_s <= plan.pulse_s:
            return plan.pressure_pa, FILL
        if clock_s >= plan.pulse_s:
            return plan.hold_pa, HOLD
        share = (plan.pulse_s - clock_s) / period_s
        return share * plan.pressure_pa + (1.0 - share) * plan.hold_pa, FILL

    def _command_for_force(self, force_n: float) -> float:
        # The pressure-to-force map of the estimate, inverted: p = p_kiss + F / A.
        return self.estimate.kiss_pressure_pa + force_n / self.model_settings.piston_area_m2

    def _torque_law(self) -> EngagementController:
        return TorqueLaw(self._torque_settings, self.model_settings)

    def _lesson(self, record: EngagementRecord) -> Lesson:
        return learn(record, self.model_settings, self.estimate, self.learning_settings,
                     self.force_settings)

    def plan_text(self) -> str:
        plan = self.plan
        return (f"fill pulse {plan.pressure_pa / 1e5:.4g} bar for {plan.pulse_s * 1e3:.4g} ms, "
                f"then {plan.hold_pa / 1e5:.4g} bar to the kiss at "
                f"{plan.kiss_time_s * 1e3:.4g} ms ({self.estimate_text(self.estimate)})")

    def estimate_text(self, estimate: HydraulicEstimate) -> str:
        return (f"kiss pressure {estimate.kiss_pressure_pa / 1e5:.5g} bar, fill time constant "
                f"{estimate.fill_time_constant_s:.4g} s")


def _ms(time_s: float | None) -> str:
    return "none" if time_s is None else f"{time_s * 1e3:.2f} ms"
