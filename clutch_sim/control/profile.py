"""The target slip of an engagement: from the slip measured at the start down to zero."""

import math

# The profile's steepest slip rate, in |s0| / T (at u = 1/2), and largest slip acceleration,
# in |s0| / T^2 (at u = 1/2 -+ sqrt(3) / 6).
PEAK_RATE = 1.875
PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)


class SlipProfile:
    """s_ref(t) = s0 (1 - 10 u^3 + 15 u^4 - 6 u^5) with u = (t - t0) / T clamped to [0, 1].

    A quintic smoothstep: slip rate and slip acceleration are zero at both ends. The torque of
    a slipping clutch is proportional to the slip rate, so the torque rises from zero and
    returns to zero at lock (the torque step there stays small even if the lock comes a little
    early or late: it grows with the square of the timing error), and its rate of change starts
    and ends at zero."""

    def __init__(self, start_slip_rad_s: float, start_time_s: float, engagement_time_s: float):
        self.start_slip_rad_s = start_slip_rad_s
        self.start_time_s = start_time_s
        self.engagement_time_s = engagement_time_s

    @property
    def end_time_s(self) -> float:
        return self.start_time_s + self.engagement_time_s

    def _progress(self, time_s: float) -> float:
        return min(1.0, max(0.0, (time_s - self.start_time_s) / self.engagement_time_s))

    def slip_rad_s(self, time_s: float) -> float:
        u = self._progress(time_s)
        return self.start_slip_rad_s * (1.0 - u**3 * (10.0 - 15.0 * u + 6.0 * u * u))

    def slip_rate_rad_s2(self, time_s: float) -> float:
        u = self._progress(time_s)
        return -30.0 * self.start_slip_rad_s * (u * (1.0 - u))**2 / self.engagement_time_s

    def slip_acceleration_rad_s3(self, time_s: float) -> float:
        """The slip rate's derivative (0 outside the profile)."""
        u = self._progress(time_s)
        return -60.0 * self.start_slip_rad_s * u * (1.0 - u) * (1.0 - 2.0 * u) / (
            self.engagement_time_s ** 2)

    def slip_jerk_rad_s4(self, time_s: float) -> float:
        """The slip acceleration's derivative (0 outside the profile; it steps at both
        ends)."""
        u = self._progress(time_s)
        if time_s <= self.start_time_s or u == 1.0:
            return 0.0
        return -60.0 * self.start_slip_rad_s * (1.0 - 6.0 * u + 6.0 * u * u) / (
            self.engagement_time_s ** 3)


def shortest_time_s(start_slip_rad_s: float, max_rate_rad_s2: float,
                    max_acceleration_rad_s3: float) -> float:
    """The shortest engagement time whose profile from `start_slip_rad_s` keeps within a slip
    rate and a slip acceleration (magnitudes)."""
    slip = abs(start_slip_rad_s)
    return max(PEAK_RATE * slip / max_rate_rad_s2,
               math.sqrt(PEAK_ACCELERATION * slip / max_acceleration_rad_s3))
