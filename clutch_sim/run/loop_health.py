"""Statistics of a real-time loop: ticks, overruns, lateness and the spread of its period."""

from array import array
from dataclasses import dataclass

HISTOGRAM_LIMIT_US = 20_000  # deviations from here up share the last bucket


@dataclass(frozen=True)
class Window:
    """What the loop did since the previous look (a diagnostics period)."""

    ticks: int
    overruns: int  # whole periods lost in it
    overruns_after_chunk: int = 0  # of them, right after a marked tick (see mark_next_tick)


class LoopHealth:
    """Fed once per tick with steady-clock times in ns. Keeps a 1 µs histogram of the
    period deviation |t[k] - t[k-1] - period| of every tick, late ones included, so the
    percentiles are those a subscriber of the ticks sees and cost nothing per tick."""

    def __init__(self, period_ns: int):
        self.period_ns = period_ns
        self.ticks = 0
        self.overruns = 0  # whole periods lost
        self.late_ticks = 0  # ticks that lost one or more periods: one per stall
        self.worst_lateness_ns = 0
        self.behind_periods = 0  # periods simulated time is behind wall time
        self._window_ticks = 0
        self._window_overruns = 0
        self._window_marked_overruns = 0
        self._marked = False
        self.marked_late_ticks = 0  # late ticks right after a marked one (see mark_next_tick)
        self.marked_overruns = 0
        self._previous_start_ns: int | None = None
        self._deviation_counts = array("q", bytes(8 * (HISTOGRAM_LIMIT_US + 1)))

    def record_tick(self, start_ns: int, lateness_ns: int, missed_periods: int,
                    behind_periods: int = 0) -> None:
        """A tick that started at `start_ns`, `lateness_ns` after its deadline, having
        skipped `missed_periods` whole periods (overruns), leaving simulated time
        `behind_periods` periods behind wall time."""
        self.ticks += 1
        self._window_ticks += 1
        self._window_overruns += missed_periods
        self.overruns += missed_periods
        self.late_ticks += missed_periods > 0
        if self._marked:
            self.marked_late_ticks += missed_periods > 0
            self.marked_overruns += missed_periods
            self._window_marked_overruns += missed_periods
            self._marked = False
        self.worst_lateness_ns = max(self.worst_lateness_ns, lateness_ns)
        self.behind_periods = behind_periods
        if self._previous_start_ns is not None:
            deviation_us = abs(start_ns - self._previous_start_ns - self.period_ns) // 1000
            self._deviation_counts[min(deviation_us, HISTOGRAM_LIMIT_US)] += 1
        self._previous_start_ns = start_ns

    def mark_next_tick(self) -> None:
        """The work just done may delay the next tick (a recording finished a chunk): the
        statistics count the periods such ticks lose apart, to tell their share."""
        self._marked = True

    def behind_ms(self) -> float:
        """How far simulated time is behind wall time, ms (0 while the plant keeps up)."""
        return self.behind_periods * self.period_ns / 1e6

    def take_window(self) -> Window:
        """Ticks and lost periods since the previous call (over a 1 s diagnostics period the
        ticks are the achieved rate)."""
        window = Window(self._window_ticks, self._window_overruns,
                        self._window_marked_overruns)
        self._window_ticks = self._window_overruns = self._window_marked_overruns = 0
        return window

    def period_deviation_percentile_us(self, fraction: float) -> int:
        """The smallest whole µs that at least `fraction` of the measured periods deviate by
        no more than (0 before two ticks)."""
        total = sum(self._deviation_counts)
        needed, seen = fraction * total, 0
        for deviation_us, count in enumerate(self._deviation_counts):
            seen += count
            if count and seen >= needed:
                return deviation_us
        return 0

    def statistics(self) -> dict[str, float]:
        return {"ticks": self.ticks, "overruns": self.overruns, "late_ticks": self.late_ticks,
                "overruns_after_chunk": self.marked_overruns,
                "late_ticks_after_chunk": self.marked_late_ticks,
                "worst_lateness_us": self.worst_lateness_ns / 1000.0,
                "behind_wall_time_ms": self.behind_ms(),
                "period_deviation_p50_us": self.period_deviation_percentile_us(0.50),
                "period_deviation_p99_us": self.period_deviation_percentile_us(0.99),
                "period_deviation_max_us": self.period_deviation_percentile_us(1.0)}
