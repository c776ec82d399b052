"""The example engagement controller (clutch_sim.control): its profile and rate limit, and the
closed loop against the default plant through the session, from the demo's initial state."""

import math
from dataclasses import replace
from typing import NamedTuple

import pytest

from clutch_sim.config.parameters import Params, validate
from clutch_sim.control.engagement import EngagementController, EngagementSettings
from clutch_sim.control.profile import (
    PEAK_ACCELERATION,
    PEAK_RATE,
    SlipProfile,
    shortest_time_s,
)
from clutch_sim.control.rate_limit import RateLimiter
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import Sample
from clutch_sim.run.headless import scenario_params
from clutch_sim.run.scenario import load_scenario
from clutch_sim.run.session import Session
from support import CONFIG

# The demo's start: base at 200 rad/s, follower standing, no drive or load torque.
DEMO_PARAMS = scenario_params(validate({}), load_scenario(CONFIG / "scenarios" /
                                                          "engagement.yaml"))
# The plant's own values, not the controller's idea of them.
TORQUE_PER_FORCE_M = DEMO_PARAMS["friction.kinetic_coefficient"] * effective_radius_m(
    DEMO_PARAMS["geometry.outer_diameter"], DEMO_PARAMS["geometry.inner_diameter"],
    DEMO_PARAMS["geometry.half_angle"])
BASE_KG_M2, FOLLOWER_KG_M2 = (DEMO_PARAMS["plant.base_inertia"],
                              DEMO_PARAMS["plant.follower_inertia"])
REDUCED_INERTIA_KG_M2 = BASE_KG_M2 * FOLLOWER_KG_M2 / (BASE_KG_M2 + FOLLOWER_KG_M2)
SLIP_RATE_PER_FORCE = TORQUE_PER_FORCE_M / REDUCED_INERTIA_KG_M2  # rad/s^2 per N, slipping
THRESHOLD_N = DEMO_PARAMS["friction.threshold_force"]
PERIOD_S = 1.0 / DEMO_PARAMS["sim.publish_rate"]


# ---------------------------------------------------------------------------- the profile

def test_the_profile_starts_at_the_measured_slip_and_ends_at_zero_with_zero_slope():
    profile = SlipProfile(-200.0, 1.0, 0.3)
    assert profile.slip_rad_s(0.5) == profile.slip_rad_s(1.0) == -200.0
    assert profile.slip_rad_s(1.3) == profile.slip_rad_s(2.0) == 0.0
    for time_s in (0.5, 1.0, 1.3, 2.0):
        assert profile.slip_rate_rad_s2(time_s) == 0.0
    assert profile.slip_rad_s(1.15) == pytest.approx(-100.0, abs=1e-12)  # symmetric
    assert profile.slip_rate_rad_s2(1.15) == pytest.approx(PEAK_RATE * 200.0 / 0.3)
    times_s = [1.0 + 0.3 * i / 300 for i in range(301)]
    slips = [profile.slip_rad_s(t) for t in times_s]
    assert all(a <= b for a, b in zip(slips, slips[1:], strict=False))  # never overshoots


def test_the_profile_rate_is_the_derivative_of_its_slip_and_its_peaks_are_as_stated():
    profile, step_s = SlipProfile(150.0, 0.0, 0.25), 1e-6
    times_s = [0.25 * i / 1000 for i in range(1, 1000)]
    for time_s in times_s:
        difference = (profile.slip_rad_s(time_s + step_s)
                      - profile.slip_rad_s(time_s - step_s)) / (2 * step_s)
        assert profile.slip_rate_rad_s2(time_s) == pytest.approx(difference, rel=1e-6,
                                                                 abs=1e-6)
    rates = [abs(profile.slip_rate_rad_s2(t)) for t in times_s]
    accelerations = [abs(b - a) / (0.25 / 1000) for a, b in zip(rates, rates[1:], strict=False)]
    assert max(rates) == pytest.approx(PEAK_RATE * 150.0 / 0.25, rel=1e-9)
    assert max(accelerations) == pytest.approx(PEAK_ACCELERATION * 150.0 / 0.25**2, rel=1e-3)


@pytest.mark.parametrize("rate, acceleration", [(1000.0, 1e9), (1e9, 5000.0)])
def test_the_shortest_time_keeps_the_profile_at_its_limits(rate, acceleration):
    time_s = shortest_time_s(-200.0, rate, acceleration)
    peaks = (PEAK_RATE * 200.0 / time_s, PEAK_ACCELERATION * 200.0 / time_s**2)
    assert peaks[0] <= rate * (1 + 1e-12) and peaks[1] <= acceleration * (1 + 1e-12)
    assert math.isclose(peaks[0], rate) or math.isclose(peaks[1], acceleration)


# ------------------------------------------------------------------------- the rate limit

def test_the_rate_limit_bounds_every_step_by_the_time_since_the_last():
    limiter = RateLimiter(1000.0, 0.0, 0.0)
    assert limiter.step(100.0, 0.01) == pytest.approx(10.0)
    assert limiter.step(100.0, 0.02) == pytest.approx(20.0)
    assert limiter.step(25.0, 0.03) == 25.0  # within reach: the target itself
    assert limiter.step(-100.0, 0.04) == pytest.approx(15.0)  # down as fast as up
    assert limiter.step(100.0, 0.04) == pytest.approx(15.0)  # no time, no change
    assert limiter.step(100.0, 0.03) == pytest.approx(15.0)  # nor for an older stamp
    assert limiter.step(100.0, 0.041) == pytest.approx(16.0)  # from the latest time on


# ---------------------------------------------------------------------------- the settings

def test_the_default_settings_are_the_default_plants():
    settings = EngagementSettings()
    assert settings.torque_per_force_m == pytest.approx(TORQUE_PER_FORCE_M, rel=1e-3)
    assert settings.reduced_inertia_kg_m2 == pytest.approx(REDUCED_INERTIA_KG_M2, rel=1e-12)
    assert settings.contact_force_n > THRESHOLD_N  # the clutch stays engaged to the lock
    # The demo's 200 rad/s engage in the time asked: the limits do not stretch it.
    assert settings.engagement_time_from_s(-200.0) == settings.engagement_time_s


@pytest.mark.parametrize("changes, message", [
    ({"engagement_time_s": 0.0}, "engagement_time_s = 0.0: must be positive"),
    ({"slip_gain_n_s_rad": -1.0}, "slip_gain_n_s_rad = -1.0: must be finite and >= 0"),
    ({"force_rate_limit_n_s": math.inf}, "force_rate_limit_n_s = inf: must be finite"),
    ({"holding_force_n": 2500.0}, "holding_force_n = 2500.0: must be at most max_normal"),
    ({"slip_noise_rad_s": -0.1}, "slip_noise_rad_s = -0.1: must be finite and >= 0"),
])
def test_invalid_settings_are_refused_by_name(changes, message):
    with pytest.raises(ValueError, match=message):
        EngagementSettings(**changes)


# ------------------------------------------------------------------ the law, step by step

def feedforward_n(controller: EngagementController) -> float:
    settings = controller.settings
    rate_rad_s2 = controller.profile.slip_rate_rad_s2(controller.clock_s
                                                      + settings.feedforward_lead_s)
    return abs(rate_rad_s2) * settings.reduced_inertia_kg_m2 / settings.torque_per_force_m


def on_profile(controller: EngagementController, period: int, error_rad_s: float = 0.0):
    """The command for the measurement `period` plant periods (1 ms) after the first, its base
    speed putting the slip `error_rad_s` beyond the profile (the follower standing, the slip
    negative as in the demo)."""
    time_s = period / 1000
    return controller.command_n(time_s, -controller.profile.slip_rad_s(time_s) + error_rad_s,
                                0.0)


def started(settings: EngagementSettings | None = None) -> EngagementController:
    controller = EngagementController(settings)
    controller.command_n(0.0, 200.0, 0.0)
    return controller


def test_the_first_measurement_starts_the_profile_at_its_slip_from_an_open_clutch():
    controller = EngagementController()
    assert controller.command_n(5.0, 150.0, 30.0) == 0.0
    assert controller.profile.slip_rad_s(controller.clock_s) == -120.0
    assert controller.profile.end_time_s == controller.settings.engagement_time_s


def test_the_feedback_adds_the_proportional_and_integral_terms_to_the_feedforward():
    controller = started(EngagementSettings(force_rate_limit_n_s=1e9))
    settings = controller.settings
    for period in range(1, 101):
        command_n = on_profile(controller, period)
    assert command_n == pytest.approx(feedforward_n(controller))
    # 1 rad/s more slip than planned for 1 ms: more force, by Kp e + Ki e dt.
    assert on_profile(controller, 101, 1.0) == pytest.approx(
        feedforward_n(controller) + settings.slip_gain_n_s_rad * 1.0
        + settings.slip_integral_gain_n_rad * 1.0 * 0.001)
    # Back on the profile: the integral keeps what it gathered.
    assert on_profile(controller, 102) == pytest.approx(
        feedforward_n(controller) + settings.slip_integral_gain_n_rad * 0.001)


def test_the_integral_does_not_wind_up_while_the_command_is_held_at_a_limit():
    """For 0.11 s the slip stays 200 rad/s beyond the profile (the clutch does not respond):
    the command climbs at the rate limit to the maximum. Had the integral gathered that error
    (22 rad), it would hold the command at the maximum long after the slip is back."""
    controller = started()
    for period in range(1, 111):
        command_n = on_profile(controller, period, 200.0)
    assert command_n == controller.settings.max_normal_force_n
    for period in range(111, 211):  # back on the profile: down at the rate limit, in 56 ms
        command_n = on_profile(controller, period)
    assert command_n == pytest.approx(feedforward_n(controller), abs=1e-6)


def test_a_gap_longer_than_max_gap_pauses_the_engagement():
    """A gap up to max_gap_s (a plant catching up periods) counts whole: the plant held the
    last command that long. A longer one is a stalled loop and counts as max_gap_s: the next
    command is not one for a profile that ran on while the plant held the last command."""
    gapped, steady = started(), started()
    assert gapped.command_n(0.001, 200.0, 0.0) == steady.command_n(0.001, 200.0, 0.0)
    max_gap_s = gapped.settings.max_gap_s
    assert gapped.command_n(0.111, 200.0, 0.0) == steady.command_n(0.001 + max_gap_s, 200.0,
                                                                   0.0)
    assert gapped.clock_s == steady.clock_s == pytest.approx(0.001 + max_gap_s)


def test_the_command_ramps_to_the_holding_force_once_the_clutch_has_locked():
    controller = started()
    settings = controller.settings
    for period in range(1, 101):
        tracking_n = on_profile(controller, period)
    assert not controller.holding
    assert controller.command_n(0.101, 66.0, 66.0) == pytest.approx(
        tracking_n + settings.force_rate_limit_n_s * 0.001)
    assert controller.holding
    for period in range(102, 201):
        command_n = controller.command_n(period / 1000, 66.0, 66.0)
    assert command_n == settings.holding_force_n
    assert controller.command_n(0.201, 50.0, 66.0) == settings.holding_force_n  # it holds


def test_at_the_profile_end_the_command_turns_to_the_holding_force_whatever_the_slip():
    controller = started()
    for period in range(1, 299):
        on_profile(controller, period, 1.0)
    assert not controller.holding
    for period in (299, 300, 301):  # the clock reaches 0.3 s within a rounding
        controller.command_n(period / 1000, 1.0, 0.0)  # 1 rad/s left as the profile ends
    assert controller.holding


# ------------------------------------------------------- the law with noisy measurements

NOISY = EngagementSettings(slip_noise_rad_s=0.7)


def test_with_noise_the_error_estimate_is_the_mean_of_the_measured_errors():
    """Where the command is the feedforward itself (no feedback gains, no contact force to
    clamp to, no rate limit in reach, no lead: the first command, 0 N, is the feedforward then)
    nothing but the noise moves the measured error: the estimate is the mean of every error
    measured, the first (0: it set the profile) too."""
    controller = started(replace(NOISY, slip_gain_n_s_rad=0.0, slip_integral_gain_n_rad=0.0,
                                 contact_force_n=0.0, force_rate_limit_n_s=1e9,
                                 feedforward_lead_s=0.0))
    errors_rad_s = [0.9, -0.4, 1.3, -1.1, 0.2, 0.6]
    for period, error_rad_s in enumerate(errors_rad_s, start=1):
        assert on_profile(controller, period, error_rad_s) == feedforward_n(controller)
    assert controller.error_estimate_rad_s == pytest.approx(
        sum(errors_rad_s) / (len(errors_rad_s) + 1), abs=1e-12)


def test_with_noise_an_error_moves_the_command_by_what_removes_it_by_the_profiles_end():
    """One measurement 1 rad/s off moves the estimate by 1/n of it (n measurements so far),
    and the command by the gain that would remove that over the time left, 1 / (K t_left)
    (K = c / J_red as the settings have it), and the integral's period of that: not by
    Kp / n, which follows the noise at the rate limit early on."""
    on, off = started(replace(NOISY, force_rate_limit_n_s=1e9)), started(
        replace(NOISY, force_rate_limit_n_s=1e9))
    settings = on.settings
    for period in range(1, 50):
        assert on_profile(on, period) == on_profile(off, period)
    moved_n = on_profile(off, 50, 1.0) - on_profile(on, 50)
    time_left_s = on.profile.end_time_s - on.clock_s
    gain_n_s_rad = 1.0 / (settings.slip_rate_per_force * time_left_s)
    assert moved_n == pytest.approx(gain_n_s_rad * (1.0 + settings.slip_integral_gain_n_rad
                                                    / settings.slip_gain_n_s_rad * 0.001) / 51)


def test_with_noise_a_slip_that_reads_zero_is_no_lock():
    """Both speeds quantised to the same step read a slip of exactly 0 now and then."""
    controller = started(NOISY)
    for period in range(1, 101):
        on_profile(controller, period)
    controller.command_n(0.101, 66.0, 66.0)
    assert not controller.holding


def test_with_noise_the_profiles_end_settles_at_a_small_force_before_the_holding_ramp():
    """At the end the command stays at F_s = 0.75 R dt (the lock-up step c F_s within the jerk
    bound) for as long as F_s takes to remove twice the aim behind, 2 sigma / sqrt(n) after n
    measurements, then ramps at the rate limit to the holding force."""
    controller, period = started(NOISY), 0
    settings = controller.settings
    while not controller.holding:
        period += 1
        command_n = on_profile(controller, period)
    measurements = period  # the first and every one before this
    settle_n = 0.75 * settings.force_rate_limit_n_s * 0.001
    aim_rad_s = 2.0 * settings.slip_noise_rad_s / math.sqrt(measurements)
    settle_until_s = controller.clock_s + 2.0 * aim_rad_s / (settings.slip_rate_per_force
                                                             * settle_n)
    assert command_n == pytest.approx(settle_n)  # a rate step from the contact force
    expected_n = settle_n
    while command_n < settings.holding_force_n:
        period += 1
        command_n = controller.command_n(period / 1000, 0.0, 0.0)
        expected_n = (settle_n if controller.clock_s < settle_until_s
                      else min(settings.holding_force_n,
                               expected_n + settings.force_rate_limit_n_s * 0.001))
        assert command_n == pytest.approx(expected_n)


# -------------------------------------------------------------------------- the closed loop

class Row(NamedTuple):
    sample: Sample  # the state measured
    command_n: float  # the controller's answer to it
    target_slip_rad_s: float


class Run(NamedTuple):
    rows: list[Row]
    settings: EngagementSettings
    params: Params  # the plant's
    commands_first: bool  # the triggered plant's order: apply the command, then advance
    engagement_time_s: float  # as the profile took it
    lock: int  # the index of the first locked row

    @property
    def lock_time_s(self) -> float:
        return self.rows[self.lock].sample.time_s


def closed_loop(settings: EngagementSettings, params: Params, commands_first: bool = False,
                duration_s: float = 1.0) -> Run:
    """One command per tick: the session applies it after its next advance, as a realtime
    node does with a command that arrives between ticks, or, `commands_first`, before it, as
    a triggered node does with the command that triggers the tick."""
    session = Session(params, command_timeout_s=0.0)
    controller = EngagementController(settings)
    rows, sample = [], session.tick().sample
    while sample.time_s < duration_s:
        force_n = controller.command_n(sample.time_s, sample.base_speed_rad_s,
                                       sample.follower_speed_rad_s)
        rows.append(Row(sample, force_n, controller.profile.slip_rad_s(controller.clock_s)))
        session.receive("normal_force", force_n)
        sample = session.tick(commands_first=commands_first).sample
    lock = next(i for i, row in enumerate(rows) if row.sample.locked)
    return Run(rows, settings, params, commands_first, controller.profile.engagement_time_s,
               lock)


CASES = {
    "demo": (EngagementSettings(), DEMO_PARAMS, False),
    "follower_faster": (EngagementSettings(), DEMO_PARAMS.replace(
        {"initial.base_speed": 0.0, "initial.follower_speed": 200.0}), False),
    # A rate limit the 0.3 s profile would exceed: the profile is stretched to fit it.
    "slow_force_rate": (EngagementSettings(force_rate_limit_n_s=5000.0), DEMO_PARAMS, False),
    # A triggered plant applies the command before it advances: half a period ahead.
    "triggered": (EngagementSettings(feedforward_lead_s=0.0005), DEMO_PARAMS, True),
}


@pytest.fixture(scope="module", params=list(CASES))
def run(request) -> Run:
    return closed_loop(*CASES[request.param])


def tracking_tolerance_rad_s(run: Run) -> float:
    """What the feedforward leaves to the feedback, unopposed: (1) the contact force where
    the profile asks for less, the first and last dt_c of it, moves the slip by at most
    K F_c dt_c (K = c / J_red; the feedforward 30 |s0| J_red / (c T) (u (1 - u))^2 is below
    F_c for 1 - u < sqrt(F_c c T / (30 |s0| J_red))); (2) the controller's c and J_red against
    the plant's: that relative error of the slip covered. The feedback only shrinks both."""
    settings, time_s = run.settings, run.engagement_time_s
    start_slip = abs(run.rows[0].sample.slip_rad_s)
    contact_s = time_s * math.sqrt(settings.contact_force_n * TORQUE_PER_FORCE_M * time_s
                                   / (30.0 * start_slip * REDUCED_INERTIA_KG_M2))
    model_error = abs(SLIP_RATE_PER_FORCE * settings.reduced_inertia_kg_m2
                      / settings.torque_per_force_m - 1.0)
    return (SLIP_RATE_PER_FORCE * settings.contact_force_n * contact_s
            + model_error * start_slip)


def test_the_clutch_locks_when_the_profile_ends(run):
    """Not before the profile is within the tracking tolerance of zero (the slip follows it
    that closely), and no later than the profile's end, when the command turns to the holding
    force, plus what that ramp at the rate limit R takes to remove a residual slip e within
    the tolerance (sqrt(2 e / (K R)), K = c / J_red) and two periods: the command acts a
    period after its measurement, and the lock shows in the sample after the step."""
    tolerance = tracking_tolerance_rad_s(run)
    start_s = run.rows[0].sample.time_s
    earliest_s = next(row.sample.time_s for row in run.rows
                      if abs(row.target_slip_rad_s) <= tolerance)
    ramp_s = math.sqrt(2 * tolerance / (SLIP_RATE_PER_FORCE * run.settings.force_rate_limit_n_s))
    latest_s = start_s + run.engagement_time_s + ramp_s + 2 * PERIOD_S
    assert earliest_s <= run.lock_time_s <= latest_s, (earliest_s, run.lock_time_s, latest_s)
    assert run.engagement_time_s >= run.settings.engagement_time_s


def test_the_clutch_stays_locked_at_the_holding_force(run):
    assert all(row.sample.locked for row in run.rows[run.lock:])
    final = run.rows[-1].sample
    assert final.normal_force_n == run.settings.holding_force_n
    assert final.base_speed_rad_s == final.follower_speed_rad_s
    start = run.rows[0].sample
    assert final.base_speed_rad_s == pytest.approx(  # momentum conserved
        (BASE_KG_M2 * start.base_speed_rad_s + FOLLOWER_KG_M2 * start.follower_speed_rad_s)
        / (BASE_KG_M2 + FOLLOWER_KG_M2), rel=1e-12)


def test_the_force_stays_within_its_limits_and_its_rate(run):
    settings, rows = run.settings, run.rows
    assert all(0.0 <= row.command_n <= settings.max_normal_force_n for row in rows)
    for before, after in zip(rows, rows[1:], strict=False):
        allowed_n = settings.force_rate_limit_n_s * (after.sample.time_s - before.sample.time_s)
        assert abs(after.command_n - before.command_n) <= allowed_n * (1 + 1e-9)
    assert max(row.sample.normal_force_n for row in rows[:run.lock]) <= (
        settings.max_normal_force_n)


def test_the_lock_up_jerk_is_bounded_by_the_force_rate_limit(run):
    """While the clutch slips its torque is c F (c = kK r_eff of the plant), so between two
    samples it changes by at most c (R dt + F_th): the rate limit R, plus the threshold force
    F_th below which the plant applies none (the first force above it is felt whole). The lock
    itself is a step from c F to the locked torque, 0 between free shafts: it stays within the
    same bound because the profile brings the force to the contact force there."""
    bound_nm = TORQUE_PER_FORCE_M * (run.settings.force_rate_limit_n_s * PERIOD_S + THRESHOLD_N)
    engagement = run.rows[:run.lock + 1]
    jerks = [abs(b.sample.clutch_torque_nm - a.sample.clutch_torque_nm)
             / (b.sample.time_s - a.sample.time_s)
             for a, b in zip(engagement, engagement[1:], strict=False)]
    assert max(jerks) <= bound_nm / PERIOD_S
    lock_step_nm = abs(run.rows[run.lock].sample.clutch_torque_nm
                       - run.rows[run.lock - 1].sample.clutch_torque_nm)
    assert lock_step_nm <= bound_nm


def test_the_slip_follows_the_profile_before_the_lock(run):
    tolerance = tracking_tolerance_rad_s(run)
    errors = [abs(row.sample.slip_rad_s - row.target_slip_rad_s) for row in run.rows[:run.lock]]
    assert max(errors) <= tolerance, (max(errors), tolerance)


def test_two_runs_are_bit_identical(run):
    assert closed_loop(run.settings, run.params, run.commands_first).rows == run.rows


def test_with_a_weaker_clutch_than_assumed_the_feedback_keeps_the_slip_near_the_profile():
    """The plant's kK 10 % below the controller's: the feedforward alone would leave the
    slip 10 % of the way behind (20 rad/s). The proportional feedback alone would leave at
    most that model error's share of the profile's steepest slip rate over the loop gain
    K Kp (K = c / J_red of this plant); with the integral the slip stays closer still. Whatever
    the plant, the rate limit bounds the torque's rate while the clutch slips."""
    params = DEMO_PARAMS.replace({"friction.kinetic_coefficient": 0.27})
    settings = EngagementSettings()
    run = closed_loop(settings, params)
    plant_slip_rate_per_force = SLIP_RATE_PER_FORCE * 0.27 / 0.3
    model_error = 1.0 - plant_slip_rate_per_force * settings.reduced_inertia_kg_m2 / (
        settings.torque_per_force_m)
    steepest_rad_s2 = PEAK_RATE * 200.0 / settings.engagement_time_s
    proportional_rad_s = model_error * steepest_rad_s2 / (
        plant_slip_rate_per_force * settings.slip_gain_n_s_rad)
    errors = [abs(row.sample.slip_rad_s - row.target_slip_rad_s) for row in run.rows[:run.lock]]
    assert max(errors) <= proportional_rad_s, (max(errors), proportional_rad_s)
    assert all(row.sample.locked for row in run.rows[run.lock:])
    torque_per_force_m = TORQUE_PER_FORCE_M * 0.27 / 0.3
    slipping = run.rows[:run.lock]
    assert max(abs(b.sample.clutch_torque_nm - a.sample.clutch_torque_nm)
               for a, b in zip(slipping, slipping[1:], strict=False)) <= torque_per_force_m * (
        settings.force_rate_limit_n_s * PERIOD_S + THRESHOLD_N)
