"""Learning the kiss point from what an engagement measured, from the shaft speeds alone: a
hydraulic actuator's kiss pressure and how fast it fills (`learn`), an electromechanical
one's wear, i.e. where its kiss point is (`learn_wear`).

The clutch torque shows in the slip: between free shafts a slipping clutch decelerates the
slip at c F / J_red (c = kK r_eff, J_red = J_B J_F / (J_B + J_F)). Beyond what it did while
running free (the first `free_running_window_s`: a drag or a drive torque shows there too),
each interval between two measurements shows the mean normal force over it:

    F_k = -d (r_k - r_free) J_red / c,   r_k = (w_k - w_(k-1)) / (t_k - t_(k-1))

(d = sgn of the start slip). The first torque is the instant this force first reaches
`first_torque_force_n`, interpolated linearly between the two intervals around it. The
model (hydraulic_model) run on the commands the engagement actually sent gives the same
quantities as the controller expected them; learning compares the two:

1. Kiss pressure. Once both the plant and the model have been in contact for
   CONTACT_SETTLE_LAGS build-up time constants, both chambers follow the same valve
   pressure, so the model's chamber pressure is the plant's and F_k = g A (p_c - p_kiss):
   a line fitted through (p_c, F_k) crosses zero force at the kiss pressure, whatever the
   slope g (a friction coefficient other than the controller's scales the slope, not the
   crossing). Too narrow a pressure range for a slope: the mean of p_c - F_k / A.
2. Fill time constant. With that kiss pressure, the fill time constant whose model gives
   the first torque at the measured instant (bisection: a slower fill, a later torque).

A servo's travel does not depend on the clutch (servo_model): only where the force curve
starts does. `learn_wear` finds the wear whose model gives the first torque at the measured
instant (bisection: more wear, a later torque).

Each estimate moves by `adaptation_gain` of the way to what was found (1: all the way).
"""

import math
from dataclasses import dataclass, field, replace

from clutch_sim.control.engagement import EngagementSettings
from clutch_sim.control.hydraulic_model import (
    HydraulicEstimate,
    HydraulicModel,
    HydraulicModelSettings,
)
from clutch_sim.control.servo_model import ServoEstimate, ServoModel, ServoModelSettings
from clutch_sim.control.settings_checks import check_settings

CONTACT_SETTLE_LAGS = 6.0  # e^-6: the two chambers agree to 0.25 % of where they differed
MIN_FIT_POINTS = 5
MIN_FIT_RANGE_PA = 2.0e5  # a slope needs this much chamber pressure range
SLOPE_RANGE = (0.5, 2.0)  # a fitted slope beyond these times the piston area is not trusted
FILL_TIME_CONSTANT_RANGE_S = (1e-3, 1e3)
BISECTIONS = 40  # of the fill time constant (on a log scale) or the wear: 1e-12 of its range
# The model is run past the measured first torque by this, to see when it would have come.
HORIZON_AFTER_S = 0.05
WEAR_RANGE_M = (-0.002, 0.01)  # what wear estimate a servo's first torque can show
MIN_START_SLIP_RAD_S = 1.0  # an engagement from less shows too little deceleration to learn


@dataclass(frozen=True)
class LearningSettings:
    """How the controller detects the first torque and adapts its estimate. The slip's
    model (reduced inertia, torque per newton) is the force law's (EngagementSettings)."""

    first_torque_force_n: float = 20.0  # 27 rad/s^2 of slip deceleration on the default
    free_running_window_s: float = 0.01  # before any fill can reach the pack
    fit_min_force_n: float = 50.0  # the points of the kiss pressure fit: clearly in contact
    adaptation_gain: float = 1.0

    def __post_init__(self):
        check_settings(self)
        if not 0.0 < self.adaptation_gain <= 1.0:
            raise ValueError(f"adaptation_gain = {self.adaptation_gain}: must be in (0, 1]")


@dataclass
class EngagementRecord:
    """What one engagement measured and sent, in the controller's time (0: its first
    measurement). `commands`: (time given, the command: Pa or m)."""

    times_s: list[float] = field(default_factory=list)
    slips_rad_s: list[float] = field(default_factory=list)
    commands: list[tuple[float, float]] = field(default_factory=list)


@dataclass(frozen=True)
class Lesson:
    """What learning from one engagement found."""

    measured_first_torque_s: float | None
    expected_first_torque_s: float | None  # by the estimate it engaged with
    estimate: HydraulicEstimate | ServoEstimate  # the new one
    fit_points: int  # used for the kiss pressure (0: it was kept)


def first_crossing_s(times_s: list[float], forces_n: list[float],
                     threshold_n: float) -> float | None:
    """The instant the force first reaches `threshold_n`, linearly interpolated between the
    instants around it; None if it never does."""
    previous_s, previous_n = None, None
    for time_s, force_n in zip(times_s, forces_n, strict=True):
        if force_n >= threshold_n:
            if previous_s is None or force_n == previous_n:
                return time_s
            share = (threshold_n - previous_n) / (force_n - previous_n)
            return previous_s + share * (time_s - previous_s)
        previous_s, previous_n = time_s, force_n
    return None


def measured_forces_n(record: EngagementRecord, settings: LearningSettings,
                      force: EngagementSettings) -> list[float]:
    """The mean normal force each interval's slip deceleration shows beyond the free-running
    one; one per interval, ending at record.times_s[1:]."""
    times, slips = record.times_s, record.slips_rad_s
    if len(times) < 2:
        return []
    direction = 1.0 if slips[0] >= 0.0 else -1.0
    free = [i for i, time_s in enumerate(times) if time_s - times[0]
            <= settings.free_running_window_s]
    last_free = free[-1]
    free_rate = ((slips[last_free] - slips[0]) / (times[last_free] - times[0])
                 if last_free > 0 else 0.0)
    newton_per_rate = force.reduced_inertia_kg_m2 / force.torque_per_force_m
    forces = []
    for k in range(1, len(times)):
        span_s = times[k] - times[k - 1]
        rate = (slips[k] - slips[k - 1]) / span_s if span_s > 0.0 else free_rate
        forces.append(-direction * (rate - free_rate) * newton_per_rate)
    return forces


def learn(record: EngagementRecord, model_settings: HydraulicModelSettings,
          estimate: HydraulicEstimate, settings: LearningSettings,
          force: EngagementSettings) -> Lesson:
    """The estimate after this engagement (see the module's docstring)."""
    if len(record.times_s) < 2 or abs(record.slips_rad_s[0]) < MIN_START_SLIP_RAD_S:
        return Lesson(None, None, estimate, 0)  # no slip to show a torque: nothing learnt
    forces = measured_forces_n(record, settings, force)
    ends_s = record.times_s[1:]
    threshold_n = settings.first_torque_force_n
    measured_s = first_crossing_s(ends_s, forces, threshold_n)
    before = HydraulicModel(model_settings, estimate).run(record.commands, ends_s)
    expected_s = first_crossing_s(ends_s, [i.mean_force_n for i in before], threshold_n)
    if measured_s is None:
        # No torque at all: the fill fell far short. Fill slower next time, by as much
        # again, and learn the kiss pressure once there is contact.
        slower = _bounded(estimate.fill_time_constant_s * 2.0)
        return Lesson(None, expected_s, replace(estimate, fill_time_constant_s=slower), 0)
    kiss_pa, points = _kiss_pressure_pa(record, forces, before, measured_s, model_settings,
                                        settings)
    gain = settings.adaptation_gain
    if kiss_pa is not None:
        kiss_pa = estimate.kiss_pressure_pa + gain * (kiss_pa - estimate.kiss_pressure_pa)
    else:
        kiss_pa = estimate.kiss_pressure_pa
    fitted_s = _fill_time_constant_s(record, model_settings, kiss_pa, measured_s, threshold_n)
    # Time constants adapt on a log scale: twice as slow and half as slow weigh the same.
    fill_s = estimate.fill_time_constant_s * (fitted_s / estimate.fill_time_constant_s) ** gain
    return Lesson(measured_s, expected_s, HydraulicEstimate(kiss_pa, fill_s), points)


def learn_wear(record: EngagementRecord, model_settings: ServoModelSettings,
               estimate: ServoEstimate, settings: LearningSettings,
               force: EngagementSettings) -> Lesson:
    """A servo's wear estimate after this engagement (see the module's docstring)."""
    if len(record.times_s) < 2 or abs(record.slips_rad_s[0]) < MIN_START_SLIP_RAD_S:
        return Lesson(None, None, estimate, 0)
    forces = measured_forces_n(record, settings, force)
    ends_s = record.times_s[1:]
    threshold_n = settings.first_torque_force_n

    def first_torque_s(wear_m: float, horizon_s: float = math.inf) -> float | None:
        times_s = [t for t in ends_s if t <= horizon_s]
        intervals = ServoModel(model_settings, ServoEstimate(wear_m)).run(record.commands,
                                                                           times_s)
        return first_crossing_s(times_s, [i.mean_force_n for i in intervals], threshold_n)

    measured_s = first_crossing_s(ends_s, forces, threshold_n)
    expected_s = first_torque_s(estimate.wear_m)
    if measured_s is None:
        return Lesson(None, expected_s, estimate, 0)  # no torque: no kiss point to learn
    low, high = WEAR_RANGE_M
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        found = first_torque_s(middle, measured_s + HORIZON_AFTER_S)
        if found is not None and found < measured_s:
            low = middle  # the model's torque comes too early: the kiss point is further
        else:
            high = middle
    wear_m = estimate.wear_m + settings.adaptation_gain * (0.5 * (low + high) - estimate.wear_m)
    return Lesson(measured_s, expected_s, ServoEstimate(wear_m), 0)


def _kiss_pressure_pa(record, forces, intervals, measured_s, model_settings,
                      settings) -> tuple[float | None, int]:
    """The kiss pressure the contact's forces show, and how many intervals showed it."""
    model_contact_s = next((i.end_s for i in intervals if i.mean_force_n > 0.0), None)
    if model_contact_s is None:
        return None, 0
    settled_s = (max(measured_s, model_contact_s)
                 + CONTACT_SETTLE_LAGS * model_settings.build_up_time_constant_s)
    start_slip = abs(record.slips_rad_s[0])
    points = []
    for k, (interval, force_n) in enumerate(zip(intervals, forces, strict=True)):
        # Slipping throughout the interval: at the lock the slip stops falling mid-interval.
        slipping = min(abs(record.slips_rad_s[k]), abs(record.slips_rad_s[k + 1])) > (
            0.05 * start_slip)
        if (record.times_s[k] >= settled_s and slipping
                and force_n >= settings.fit_min_force_n
                and interval.mean_force_n >= settings.fit_min_force_n):
            points.append((interval.mean_chamber_pa, force_n))
    if len(points) < MIN_FIT_POINTS:
        return None, 0
    area_m2 = model_settings.piston_area_m2
    count = len(points)
    mean_p = sum(p for p, _ in points) / count
    mean_f = sum(f for _, f in points) / count
    spread = sum((p - mean_p) ** 2 for p, _ in points)
    if max(p for p, _ in points) - min(p for p, _ in points) >= MIN_FIT_RANGE_PA:
        slope = sum((p - mean_p) * (f - mean_f) for p, f in points) / spread
        if SLOPE_RANGE[0] * area_m2 <= slope <= SLOPE_RANGE[1] * area_m2:
            return mean_p - mean_f / slope, count
    return mean_p - mean_f / area_m2, count


def _fill_time_constant_s(record, model_settings, kiss_pa, measured_s, threshold_n) -> float:
    """The fill time constant whose model, with this kiss pressure, gives the first torque at
    `measured_s` for the commands sent (the range's end if none in it does)."""
    ends_s = [t for t in record.times_s[1:] if t <= measured_s + HORIZON_AFTER_S]

    def first_torque_s(fill_s: float) -> float:
        model = HydraulicModel(model_settings, HydraulicEstimate(kiss_pa, fill_s))
        intervals = model.run(record.commands, ends_s)
        found = first_crossing_s(ends_s, [i.mean_force_n for i in intervals], threshold_n)
        return math.inf if found is None else found

    low, high = (math.log(bound) for bound in FILL_TIME_CONSTANT_RANGE_S)
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        if first_torque_s(math.exp(middle)) < measured_s:
            low = middle  # the model's torque comes too early: it fills too fast
        else:
            high = middle
    return math.exp(0.5 * (low + high))


def _bounded(fill_s: float) -> float:
    return min(FILL_TIME_CONSTANT_RANGE_S[1], max(FILL_TIME_CONSTANT_RANGE_S[0], fill_s))
