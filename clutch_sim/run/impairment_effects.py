"""What one impairment does, publish period by publish period (issue 25).

`ValueChain` impairs a field's value (bias, noise, quantisation, hold, stuck sensor, in
that order); `MessageLink` drops and delays the messages of a state topic the node
publishes; `CommandLink` drops and delays the commands the node receives. A chain is handed
the period's normal; a link looks up the period's uniform in the impairment's
`ImpairmentStream` where it can drop: the draws are the period's, whatever is used of them.

Settings are live through `update()` except `seed` and `delay_periods`, fixed at start.
"""

import math
from collections import deque

from clutch_sim.config.impairments import Impairment
from clutch_sim.run.impairment_streams import ImpairmentStream

# A stuck_at time reached within this of a period's time fires in that period: period times
# are sums of floats, a configured 0.3 s may be the period at 0.29999999999999993 s.
STUCK_TIME_TOLERANCE_S = 1e-9


def _checked_update(current: Impairment, new: Impairment) -> Impairment:
    """`new` if it only changes live settings of `current`."""
    fixed = ("name", "topic", "field", "joint", "seed", "delay_periods")
    changed = [key for key in fixed if getattr(new, key) != getattr(current, key)]
    if changed:
        raise ValueError(f"impairment {current.name!r}: {', '.join(changed)} cannot change "
                         "while running")
    return new


class ValueChain:
    """The value effects of one impairment on one field.

    Each period `impair()` applies, in order: `bias` (added), `noise_std` times the period's
    standard normal, `quantization` q: q * round(x / q), ties to even; `hold_periods` N:
    a new value only every N periods counted from the first period (the first after a reset
    too), the held one between; `stuck_at_s`: in the first period whose time reaches it the
    value is impaired as usual, and that value is repeated every later period (a sensor
    fault, until `reset()`). Effects left at their defaults are skipped, so a Bool field
    (which takes `stuck_at_s` only) stays a bool and a value without effects keeps its bits
    (-0.0 + 0.0 would not). A non-finite result, impossible with the refused ranges but
    for an exact value near the float limit, gives the last finite one instead (0.0 before
    any)."""

    def __init__(self, impairment: Impairment):
        self.impairment = impairment
        self._hold_start_index: int | None = None  # the period the hold count starts from
        self._held: float | bool = 0.0
        self._stuck_armed = impairment.stuck_at_s is not None
        self._stuck: float | bool | None = None  # the value the sensor is stuck at
        self.stuck_period: int | None = None  # the period it stuck in (None: not stuck)
        self._last_finite: float | bool = 0.0

    @property
    def is_stuck(self) -> bool:
        return self._stuck is not None

    def update(self, impairment: Impairment) -> None:
        """New live settings (bias, noise_std, quantization, hold_periods, stuck_at_s); the
        hold count and a stuck sensor are kept. A changed stuck_at_s, the sensor not stuck,
        fires when time reaches it (at once if it already has)."""
        previous_stuck_at_s = self.impairment.stuck_at_s
        self.impairment = _checked_update(self.impairment, impairment)
        if self._stuck is None and impairment.stuck_at_s != previous_stuck_at_s:
            self._stuck_armed = impairment.stuck_at_s is not None

    def reset(self, time_s: float) -> None:
        """~/reset at simulated time `time_s`: the sensor unsticks, the next period starts a
        new hold count, and a stuck_at_s later than `time_s` fires again (an earlier or
        equal one has fired and does not)."""
        stuck_at_s = self.impairment.stuck_at_s
        self._stuck = self.stuck_period = None
        self._stuck_armed = stuck_at_s is not None and stuck_at_s > time_s
        self._hold_start_index = None

    def impair(self, period_index: int, time_s: float, exact: float | bool,
               normal: float) -> float | bool:
        """The impaired value of the period `period_index` at simulated time `time_s`, from
        the field's exact value and the period's standard normal draw."""
        settings = self.impairment
        value = exact
        if settings.bias:
            value += settings.bias
        if settings.noise_std:
            value += settings.noise_std * normal
        if settings.quantization:
            steps = value / settings.quantization
            if math.isfinite(steps):  # round() of inf or nan raises
                value = settings.quantization * round(steps)
        if self._hold_start_index is None:
            self._hold_start_index = period_index
        hold_periods = settings.hold_periods
        if hold_periods == 1 or (period_index - self._hold_start_index) % hold_periods == 0:
            self._held = value
        else:
            value = self._held
        if self._stuck_armed and time_s >= settings.stuck_at_s - STUCK_TIME_TOLERANCE_S:
            self._stuck_armed = False
            self._stuck, self.stuck_period = value, period_index
        if self._stuck is not None:
            value = self._stuck
        if not math.isfinite(value):
            return self._last_finite
        self._last_finite = value
        return value


def is_dropped(impairment: Impairment, stream: ImpairmentStream, period_index: int) -> bool:
    """Whether the message of period `period_index` is dropped: the period's uniform below
    `drop_rate` (not looked up at 0, which drops nothing)."""
    rate = impairment.drop_rate
    return rate > 0.0 and stream.uniform(period_index) < rate


class MessageLink:
    """The message effects on a state topic the node publishes. Each period a sample enters
    and is dropped with probability `drop_rate` (is_dropped), then waits
    `delay_periods` periods in a FIFO that starts, and restarts after `reset()`, full of the
    first sample sent: every period from the first publishes something, except the send
    period of a dropped sample, whose slot stays empty."""

    def __init__(self, impairment: Impairment):
        self.impairment = impairment
        self._queue: deque | None = None  # None: fill with the next sample sent
        self.dropped_count = 0

    @property
    def queue_length(self) -> int:
        """The samples waiting (dropped slots included)."""
        return len(self._queue) if self._queue is not None else 0

    def update(self, impairment: Impairment) -> None:
        """A new live drop_rate; the queue is kept."""
        self.impairment = _checked_update(self.impairment, impairment)

    def reset(self) -> None:
        """~/reset: the queue refills with the next sample sent."""
        self._queue = None

    def send(self, sample, stream: ImpairmentStream, period_index: int):
        """The sample to publish in period `period_index`, or None if nothing is (a dropped
        slot); `stream`: the impairment's."""
        if self._queue is None:
            self._queue = deque([sample] * self.impairment.delay_periods)
        dropped = is_dropped(self.impairment, stream, period_index)
        self.dropped_count += dropped
        self._queue.append(None if dropped else sample)
        return self._queue.popleft()


class CommandLink:
    """The message effects on a command topic the node receives: a command received in
    period k is discarded with probability `drop_rate` (is_dropped), else applied in period
    k + `delay_periods`, in the order received."""

    def __init__(self, impairment: Impairment):
        self.impairment = impairment
        self._queue: deque[tuple[int, object]] = deque()  # (period to apply, value)
        self.dropped_count = 0

    @property
    def queue_length(self) -> int:
        """The commands waiting to be applied."""
        return len(self._queue)

    def update(self, impairment: Impairment) -> None:
        """A new live drop_rate; the queued commands are kept."""
        self.impairment = _checked_update(self.impairment, impairment)

    def reset(self) -> None:
        """~/reset: the commands waiting are discarded."""
        self._queue.clear()

    def receive(self, value, stream: ImpairmentStream, period_index: int) -> bool:
        """A command received in period `period_index`; True if it is dropped (the caller
        logs a `command_dropped` event); `stream`: the impairment's."""
        if is_dropped(self.impairment, stream, period_index):
            self.dropped_count += 1
            return True
        self._queue.append((period_index + self.impairment.delay_periods, value))
        return False

    def due(self, period_index: int) -> list:
        """The commands to apply in period `period_index`, in the order received."""
        ready = []
        while self._queue and self._queue[0][0] <= period_index:
            ready.append(self._queue.popleft()[1])
        return ready
