"""A value that moves towards its target no faster than a rate."""


class RateLimiter:
    """Steps `value` towards a target by at most `rate_per_s` times the time since the last
    step. Time that does not advance (a repeated or older stamp) allows no change."""

    def __init__(self, rate_per_s: float, value: float, time_s: float):
        self.rate_per_s = rate_per_s
        self.value = value
        self.time_s = time_s

    def step(self, target: float, time_s: float) -> float:
        allowed = self.rate_per_s * max(0.0, time_s - self.time_s)
        self.value = min(self.value + allowed, max(self.value - allowed, target))
        self.time_s = max(self.time_s, time_s)
        return self.value
