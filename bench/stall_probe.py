"""The machine's own share of overruns: the node's timing scheme with no work and no ROS.

Run: python bench/stall_probe.py --rate 1000 --duration 60 [--guard-us 300] [--fifo-prio 50]

The same loop as msg_adapters.realtime_loop.RealtimeLoop (1 ns timer slack, SCHED_FIFO, a fixed
deadline grid, a timed wait until the guard window, then a busy-wait), but the wait is a
plain sleep and the tick does nothing. Whatever periods this loop loses, the machine took:
a vCPU that the hypervisor stops, or wakes late from a sleep. bench/node_realtime.py runs it
beside the bare and the product node so their overruns can be read against it. Prints one
JSON line: the node's loop statistics (clutch_sim.run.loop_health: ticks, overruns, late_ticks,
period deviation, ...) and the longest gap seen between two clock reads of the busy-wait.
"""

import argparse
import json
import signal
import time

from clutch_sim.run.loop_health import LoopHealth
from msg_adapters.scheduling import set_fifo_priority, set_timer_slack


def run(period_ns: int, guard_ns: int, duration_s: float, warmup_s: float) -> dict:
    clock = time.monotonic_ns
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    start = clock()
    measure_from, end = start + round(warmup_s * 1e9), start + round(
        (warmup_s + duration_s) * 1e9)
    health, longest_gap_ns = None, 0  # counted from the end of the warm-up
    deadline = start + period_ns
    while not stop:
        remaining = deadline - clock()
        if remaining > guard_ns:
            time.sleep((remaining - guard_ns) * 1e-9)
        now = clock()
        while now < deadline:
            previous, now = now, clock()
            longest_gap_ns = max(longest_gap_ns, now - previous)
        if now >= end:
            break
        lost = (now - deadline) // period_ns
        if health is None and now >= measure_from:
            health, longest_gap_ns = LoopHealth(period_ns), 0
        if health is not None:
            health.record_tick(now, now - deadline, lost)
        deadline += (1 + lost) * period_ns
    report = (health or LoopHealth(period_ns)).statistics()
    return {**report, "longest_busy_gap_us": longest_gap_ns / 1000.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rate", type=float, default=1000.0, help="ticks per second")
    parser.add_argument("--duration", type=float, default=60.0, help="measured s")
    parser.add_argument("--warmup", type=float, default=2.0, help="s before measuring")
    parser.add_argument("--guard-us", type=float, default=300.0,
                        help="busy-waited end of each period, us")
    parser.add_argument("--fifo-prio", type=int, default=50, help="0: normal scheduling")
    args = parser.parse_args()
    set_timer_slack(1)
    set_fifo_priority(args.fifo_prio)
    report = run(round(1e9 / args.rate), round(args.guard_us * 1000), args.duration,
                 args.warmup)
    print(json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
