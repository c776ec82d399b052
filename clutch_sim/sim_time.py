"""Simulated time, converted between seconds and nanoseconds in this one place.

The plant counts fixed steps: its time is ``steps / step_rate_hz`` seconds (the CSV
``time`` column). Message stamps and bag log times are that time rounded to whole
nanoseconds; a recorded time read back is its nanoseconds times 1e-9.
"""

NS_PER_S = 1_000_000_000


def time_at_step_s(steps: int, step_rate_hz: float) -> float:
    """The simulated time after `steps` fixed steps."""
    return steps / step_rate_hz


def to_ns(time_s: float) -> int:
    """Seconds to whole nanoseconds (stamps, log times, periods)."""
    return round(time_s * 1e9)


def to_s(time_ns: int) -> float:
    """Nanoseconds (a stamp or log time read back) to seconds."""
    return time_ns * 1e-9


def split_ns(time_ns: int) -> tuple[int, int]:
    """A time in nanoseconds as the (sec, nanosec) of a ROS time stamp."""
    return divmod(time_ns, NS_PER_S)
