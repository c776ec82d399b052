"""Slip-speed tracking engagement: from open to locked along a target slip profile.

From each measurement (base and follower speed at a time stamp), while engaging:

    e    = d (w - s_ref(t))                     slip error, rad/s (d = sgn of the start slip)
    F_ff = -d s_ref'(t + t_lead) J_red / c      the force the profile's slip rate takes
    F    = F_ff + Kp e + Ki integral(e dt)      clamped to [contact_force_n, max_normal_force_n]

with w = wF - wB the measured slip, c = kK r_eff the clutch torque per newton of normal force
(`torque_per_force_m`) and J_red = J_B J_F / (J_B + J_F) the inertia the slip sees: a slipping
clutch between free shafts changes the slip at -sgn(w) c F / J_red. The feedforward looks
ahead to the middle of the period the command will act over (`feedforward_lead_s`): a realtime
plant applies a command at its next tick and holds it one period, 1.5 periods after the
measurement; a triggered one applies it at once and then advances, 0.5 periods. The
integral stops while the command is held at a limit in the direction the error pushes (no
wind-up). The profile takes `engagement_time_s`, or longer when its feedforward would need more
than FEEDFORWARD_SHARE of the force or of the force rate limit: a profile the limits cannot
follow ends with the slip behind and a hard lock.

Once the measured slip is within `lock_slip_rad_s` of zero (the plant has locked), or the
profile has ended, the command ramps to `holding_force_n` and stays there.

With noisy measurements (`slip_noise_rad_s` = sigma > 0, the standard deviation of the
measured slip's noise; 0, the default, leaves the law above as it is) one measurement says
little where it matters: near the lock the slip left is a fraction of a rad/s, and sigma on a
vehicle's speed sensors (config/impairments/realistic_sensors.yaml) 0.7 rad/s. The clutch
locks the instant the true slip reaches zero, with a torque step c F: F must be near the
contact force then, which the feedforward alone is only in the profile's last ~10 ms. A PI on
the measured error turns the noise into force chatter at the rate limit, the slip wanders
tenths of a rad/s off the profile and the clutch locks early with a step of several N m. So:

* The PI acts on an estimate of the slip error. The feedforward makes the slip follow the
  profile; what moves it off is the command's part beyond the feedforward, at -K (F - F_ff)
  (K = c / J_red). Each measurement moves the estimate by that (the model's prediction) and
  then 1/n of the way to the measured error (n the measurements so far): the Kalman gain of a
  model trusted exactly under white noise, so the estimate is what the n measurements say on
  average, sigma / sqrt(n) uncertain (0.04 rad/s after the 300 of the default profile). The
  noise of the first measurement, which set the profile's start, averages away with the rest.
* Its gains are scaled down to at most what removes the estimated error by the profile's end
  (a loop gain of 1 / t_left): faster would follow the estimate's own early noise.
* It aims NOISE_MARGIN_SIGMAS of that uncertainty behind the profile (in proportion to the
  time elapsed): a slip left behind at the end is removed gently, one that ran ahead locks
  early with the feedforward's force.
* A measured slip within lock_slip_rad_s proves nothing (both speeds, quantised, read the same
  a few % of the time): holding begins at the profile's end, at the settle force F_s =
  max(contact_force_n, SETTLE_SHARE R dt) (dt the measurement period) for as long as F_s takes
  to remove twice the margin, the most the estimate leaves (2 margin / (K F_s)); then the ramp
  to holding_force_n.

The estimate trusts the model: with noise, a clutch weaker or stronger than the settings is
followed less closely than with exact measurements, and a command link's delay belongs in
`feedforward_lead_s` (the feedforward must act when planned for the prediction to hold).

Each command differs from the previous by at most `force_rate_limit_n_s` times the time between
their measurements. While the plant holds each command one period (lockstep, or a realtime
plant keeping pace) its force then changes no faster than the limit, and the torque of the
slipping clutch, c F, no faster than c times it (plus one threshold force where the friction
sets in). A plant that caught up k periods held the last command k periods: the next may move
k periods' worth at once.

t is the controller's clock: it advances with the measurements' stamps, but by at most
`max_gap_s` from one to the next. A longer gap is the loop stalling while the plant holds the
last command (at the start: 0 N, the slip unchanged): the engagement pauses, instead of finding
the slip far behind a profile that ran on.
"""

import math
from dataclasses import dataclass

from clutch_sim.control.profile import SlipProfile, shortest_time_s
from clutch_sim.control.rate_limit import RateLimiter
from clutch_sim.control.settings_checks import check_settings

FEEDFORWARD_SHARE = 0.5  # of the force and of its rate limit; the rest is the feedback's
# With noise, the aim behind the profile in standard deviations of the slip error's estimate:
# a slip run ahead by more than the aim is a 2 % chance, and then it locks near the end.
NOISE_MARGIN_SIGMAS = 2.0
# With noise, the settle force after the profile in force steps R dt the rate limit allows a
# period: the lock-up step c F_s stays a quarter below the jerk bound c R dt, and the force
# still removes the slip left soon after the profile's end.
SETTLE_SHARE = 0.75
POSITIVE = ("engagement_time_s", "max_normal_force_n", "force_rate_limit_n_s",
            "torque_per_force_m", "reduced_inertia_kg_m2", "max_gap_s")


@dataclass(frozen=True)
class EngagementSettings:
    """Defaults for the default plant of config/cone_clutch.yaml engaging from the demo's
    200 rad/s slip: its feedforward peaks at 912 N and changes at most 9,360 N/s, within
    FEEDFORWARD_SHARE of the limits, so the profile takes the 0.3 s asked."""

    engagement_time_s: float = 0.3
    max_normal_force_n: float = 2000.0
    holding_force_n: float = 1500.0  # 160 N m of static capacity on the default clutch
    # Above the plant's 1 N threshold: the clutch stays engaged and locks as the slip ends.
    contact_force_n: float = 5.0
    force_rate_limit_n_s: float = 20000.0
    torque_per_force_m: float = 0.0914  # kK r_eff: 0.3 x 0.3046 m
    reduced_inertia_kg_m2: float = 0.1 * 0.2 / (0.1 + 0.2)
    feedforward_lead_s: float = 0.0015  # 1.5 periods of a realtime plant at 1 kHz
    max_gap_s: float = 0.01  # a realtime plant catches up at most 10 periods in a tick
    # The slip loop gain Kp c / J_red is 137 1/s (a 7 ms time constant): with the command
    # acting one period after its measurement the loop stays stable with eight periods more.
    slip_gain_n_s_rad: float = 100.0
    slip_integral_gain_n_rad: float = 1000.0  # integral time Kp / Ki = 0.1 s
    lock_slip_rad_s: float = 0.001  # the plant's velocity tolerance: it has locked below it
    # The measured slip's noise, its standard deviation (both speeds' noise and quantisation:
    # 0.71 with realistic_sensors.yaml); 0: exact measurements. The module's docstring.
    slip_noise_rad_s: float = 0.0

    def __post_init__(self):
        check_settings(self, POSITIVE)
        for name in ("contact_force_n", "holding_force_n"):
            if getattr(self, name) > self.max_normal_force_n:
                raise ValueError(f"{name} = {getattr(self, name)}: must be at most "
                                 f"max_normal_force_n ({self.max_normal_force_n})")

    @property
    def slip_rate_per_force(self) -> float:
        """K = c / J_red, rad/s^2 per N: how fast a slipping clutch changes the slip."""
        return self.torque_per_force_m / self.reduced_inertia_kg_m2

    def engagement_time_from_s(self, start_slip_rad_s: float) -> float:
        """The profile's duration from this slip: engagement_time_s, or what the limits need."""
        return max(self.engagement_time_s, shortest_time_s(
            start_slip_rad_s,
            FEEDFORWARD_SHARE * self.max_normal_force_n * self.slip_rate_per_force,
            FEEDFORWARD_SHARE * self.force_rate_limit_n_s * self.slip_rate_per_force))


class EngagementController:
    """One engagement: the first measurement starts the profile at the slip it shows, the
    clutch taken to be open then (the command starts from 0 N). Not thread safe."""

    def __init__(self, settings: EngagementSettings | None = None):
        self.settings = settings or EngagementSettings()
        self.profile: SlipProfile | None = None
        self.holding = False  # ramping to, then keeping, the holding force
        self._limiter: RateLimiter | None = None
        self._integral_rad = 0.0
        self._direction = 1.0
        self.clock_s = 0.0  # the controller's time since the first measurement
        self._stamp_s = 0.0  # the latest measurement's
        # With noise (slip_noise_rad_s > 0): the slip error's estimate, the measurements it
        # averages, the last command's part beyond the feedforward and the aim behind.
        self.error_estimate_rad_s = 0.0
        self._measurements = 0
        self._feedback_n = 0.0
        self._margin_rad_s = 0.0
        self._settle_force_n = 0.0
        self._settle_until_s = 0.0  # the settle force until then, once holding

    def command_n(self, time_s: float, base_speed_rad_s: float,
                  follower_speed_rad_s: float) -> float:
        """The normal force command, N, for the state measured at `time_s` (a stamp)."""
        settings = self.settings
        slip_rad_s = follower_speed_rad_s - base_speed_rad_s
        if self.profile is None:
            self.profile = SlipProfile(slip_rad_s, 0.0,
                                       settings.engagement_time_from_s(slip_rad_s))
            self._limiter = RateLimiter(settings.force_rate_limit_n_s, 0.0, 0.0)
            self._direction = 1.0 if slip_rad_s >= 0.0 else -1.0
            self._stamp_s = time_s
        step_s = min(settings.max_gap_s, max(0.0, time_s - self._stamp_s))
        self.clock_s += step_s
        self._stamp_s = max(self._stamp_s, time_s)
        noisy = settings.slip_noise_rad_s > 0.0
        if not self.holding and ((abs(slip_rad_s) <= settings.lock_slip_rad_s and not noisy)
                                 or self.clock_s >= self.profile.end_time_s):
            self.holding = True
            if noisy:
                self._start_settling(step_s)
        if self.holding:
            target_n = (self._settle_force_n if self.clock_s < self._settle_until_s
                        else settings.holding_force_n)
            return self._limiter.step(target_n, self.clock_s)
        return self._tracking_command_n(slip_rad_s, step_s)

    def feedforward_n(self, clock_s: float) -> float:
        """F_ff: the force the profile's slip rate takes, `feedforward_lead_s` ahead."""
        settings = self.settings
        slip_rate_rad_s2 = self.profile.slip_rate_rad_s2(clock_s + settings.feedforward_lead_s)
        return (-self._direction * slip_rate_rad_s2 * settings.reduced_inertia_kg_m2
                / settings.torque_per_force_m)

    def _error_rad_s(self, slip_rad_s: float, step_s: float) -> float:
        """The slip error the PI acts on: the measured one, or with noise the estimate less
        the aim behind the profile (the module's docstring)."""
        profile, clock_s = self.profile, self.clock_s
        measured_rad_s = self._direction * (slip_rad_s - profile.slip_rad_s(clock_s))
        noise_rad_s = self.settings.slip_noise_rad_s
        if noise_rad_s == 0.0:
            return measured_rad_s
        self._measurements += 1
        predicted_rad_s = (self.error_estimate_rad_s
                           - self.settings.slip_rate_per_force * self._feedback_n * step_s)
        self.error_estimate_rad_s = predicted_rad_s + (
            measured_rad_s - predicted_rad_s) / self._measurements
        self._margin_rad_s = NOISE_MARGIN_SIGMAS * noise_rad_s / math.sqrt(self._measurements)
        elapsed = min(1.0, (clock_s - profile.start_time_s) / profile.engagement_time_s)
        return self.error_estimate_rad_s - self._margin_rad_s * elapsed

    def _feedback_share(self) -> float:
        """The share of the PI gains in force: 1, or with noise at most the share that removes
        the estimated error by the profile's end (a proportional gain of J_red / (c t_left)):
        faster would follow the estimate's own noise, large while it has averaged few
        measurements."""
        settings = self.settings
        if settings.slip_noise_rad_s == 0.0:
            return 1.0
        # The loop gain Kp K (1/s) times the time left: how many times over it would remove
        # the error by the end.
        removals = (settings.slip_gain_n_s_rad * settings.slip_rate_per_force
                    * (self.profile.end_time_s - self.clock_s))
        return 1.0 if removals <= 1.0 else 1.0 / removals

    def _start_settling(self, step_s: float) -> None:
        settings = self.settings
        self._settle_force_n = max(settings.contact_force_n,
                                   SETTLE_SHARE * settings.force_rate_limit_n_s * step_s)
        self._settle_until_s = self.clock_s + 2.0 * self._margin_rad_s / (
            settings.slip_rate_per_force * self._settle_force_n)

    def _tracking_command_n(self, slip_rad_s: float, step_s: float) -> float:
        settings, clock_s = self.settings, self.clock_s
        error_rad_s = self._error_rad_s(slip_rad_s, step_s)
        feedforward_n = self.feedforward_n(clock_s)
        share = self._feedback_share()
        integral_rad = self._integral_rad + share * error_rad_s * step_s
        demand_n = (feedforward_n + share * settings.slip_gain_n_s_rad * error_rad_s
                    + settings.slip_integral_gain_n_rad * integral_rad)
        bounded_n = min(settings.max_normal_force_n, max(settings.contact_force_n, demand_n))
        command_n = self._limiter.step(bounded_n, clock_s)
        if error_rad_s * (demand_n - command_n) <= 0.0:  # not pushing into a limit
            self._integral_rad = integral_rad
        self._feedback_n = command_n - feedforward_n
        return command_n
