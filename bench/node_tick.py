"""CPU cost of one tick of the node's real-time loop, in-process, with and without recording.

Run: python bench/node_tick.py [--ticks 20000] [--repeats 5] [--rate 10000]
A ClutchSimNode (no executor, nobody subscribed) ticks --ticks times at publish rate = step
rate = --rate, each tick timed from the plant step to the state messages handed to the
middleware and, when recording, queued and written (``Recorder.write_pending``), as the
loop does. Prints the median and p99 tick over the repeats (plain and recording alternate,
so machine noise hits both alike). This is the work part of a period: the rest of it is
the executor (`spin_once`) and the busy-wait, see bench/node_realtime.py for the whole loop.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.parameter import Parameter

import msg_adapters.ros_env  # noqa: F401  (before rclpy)
from clutch_sim.headless import settle_heap
from msg_adapters.node import ClutchSimNode


def tick_times_us(rate_hz: float, ticks: int, bag: Path | None) -> list[float]:
    """Each tick's wall time in us, for a node recording to `bag` unless it is None."""
    overrides = [Parameter("sim.publish_rate", value=rate_hz),
                 Parameter("sim.step_rate", value=rate_hz)]
    if bag is not None:
        overrides += [Parameter("record.enabled", value=True),
                      Parameter("record.path", value=str(bag))]
    node = ClutchSimNode(parameter_overrides=overrides)
    recorder, clock, times = node.recorder, time.perf_counter_ns, []
    settle_heap()
    for _ in range(ticks):
        start = clock()
        node.tick(1)
        if recorder is not None:
            recorder.write_pending()
        times.append((clock() - start) / 1000)
    node.close_recording()
    node.destroy_node()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rate", type=float, default=10_000.0, help="publish and step, Hz")
    args = parser.parse_args()
    rclpy.init()
    cases = ("plain", "recording")
    medians, p99s = {case: [] for case in cases}, {case: [] for case in cases}
    with tempfile.TemporaryDirectory() as work:
        for repeat in range(args.repeats):
            for case in cases:
                bag = Path(work) / f"bag{repeat}" if case == "recording" else None
                times = sorted(tick_times_us(args.rate, args.ticks, bag))
                medians[case].append(statistics.median(times))
                p99s[case].append(times[int(0.99 * len(times))])
    rclpy.try_shutdown()
    print(f"node tick at {args.rate:g} Hz, {args.ticks} ticks, median of {args.repeats}:")
    for case in cases:
        print(f"  {case:9}: median {statistics.median(medians[case]):5.1f} us, p99 "
              f"{statistics.median(p99s[case]):6.1f} us")
    extra_us = statistics.median(medians["recording"]) - statistics.median(medians["plain"])
    print(f"  recording adds {extra_us:.1f} us per tick (medians)")


if __name__ == "__main__":
    main()
