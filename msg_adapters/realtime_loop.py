"""The realtime loop: ticks a node every publish period on the steady clock."""

import time

from clutch_sim.sim_time import to_ns


def guard_window_ns(period_ns: int) -> int:
    """The end of each period in which the executor is no longer served: 300 µs covers its
    oversleep at p99.9 (bench/studies/timing_study.py), but at most 30 % of the period, so
    that at high rates a busy wait over it does not push a SCHED_FIFO loop into the kernel's
    real-time throttling (95 %)."""
    return min(300_000, (3 * period_ns) // 10)


MAX_CATCH_UP_PERIODS = 10  # plant periods one tick may advance after the loop fell behind
SERVE_EXECUTOR_NS = 10_000_000  # however late the loop runs, callbacks wait at most this


class RealtimeLoop:
    """Ticks the node every publish period on the steady clock (bench/studies/timing_study.py
    chose this scheme on measurements): the executor serves callbacks and services until the
    guard window before the deadline; the loop then sleeps until `sim.busy_wait` before it
    and busy-waits the rest. A longer busy wait starts ticks closer to their deadline at the
    cost of CPU; a subscriber sees no difference (bench/busy_wait.py). Commands that arrive
    in the guard window wait for the next tick. A deadline missed by a whole period or more
    is an overrun. The plant then catches up, so simulated time stays with wall time, but by
    at most MAX_CATCH_UP_PERIODS per tick: a plant too slow for its step rate falls behind
    (diagnostics show by how much) instead of ticks growing without bound. A loop that is
    always late still serves the executor every SERVE_EXECUTOR_NS. Recording is written
    right after the tick."""

    def __init__(self, node, executor):
        self.node, self.executor = node, executor
        self.period_ns = to_ns(node.session.period_s)
        self.guard_ns = guard_window_ns(self.period_ns)
        self.busy_ns = min(to_ns(node.params["sim.busy_wait"]), self.guard_ns)

    def run(self, keep_running) -> None:
        clock, period, guard, busy = time.monotonic_ns, self.period_ns, self.guard_ns, self.busy_ns
        health, recorder = self.node.loop_health, self.node.recorder
        deadline = clock() + period
        served_ns, owed_periods = clock(), 0
        while keep_running():
            remaining = deadline - clock()
            if remaining > guard:
                self.executor.spin_once(timeout_sec=(remaining - guard) * 1e-9)
                served_ns = clock()
                continue
            now = clock()
            if now - served_ns > SERVE_EXECUTOR_NS:
                self.executor.spin_once(timeout_sec=0.0)
                now = served_ns = clock()
            if deadline - now > busy:
                time.sleep((deadline - now - busy) * 1e-9)
                now = clock()
            while now < deadline:
                now = clock()
            late_periods = (now - deadline) // period
            owed_periods += 1 + late_periods
            periods = min(owed_periods, MAX_CATCH_UP_PERIODS)
            owed_periods -= periods
            health.record_tick(now, now - deadline, late_periods, owed_periods)
            self.node.tick(periods)
            deadline += (1 + late_periods) * period  # never re-anchored on `now`
            if recorder is not None and recorder.write_pending():
                health.mark_next_tick()  # did finishing a chunk make the next tick late?
