"""Wall time of one tick of the node's real-time loop, in-process, with and without recording.

Run: python bench/node_tick.py [--ticks 100000] [--rate 10000]
Two ClutchSimNodes (no executor, nobody subscribed), one recording, tick --ticks times each
at publish rate = step rate = --rate, taking turns every BLOCK_TICKS ticks so that machine
noise hits both alike. Each tick is timed from the plant step to the state messages handed
to the middleware and, when recording, queued and written (``Recorder.write_pending``), as
the loop does. Prints the median and p99 tick of each. This is the work part of a period:
the rest of it is the executor (`spin_once`) and the busy-wait, see bench/node_realtime.py
for the whole loop.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.parameter import Parameter

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.run.headless import settle_heap
from msg_adapters.node import ClutchSimNode

BLOCK_TICKS = 1000


def make_node(rate_hz: float, bag: Path | None) -> ClutchSimNode:
    """A node ticking at `rate_hz`, recording to `bag` unless it is None."""
    overrides = [Parameter("sim.publish_rate", value=rate_hz),
                 Parameter("sim.step_rate", value=rate_hz)]
    if bag is not None:
        overrides += [Parameter("record.enabled", value=True),
                      Parameter("record.path", value=str(bag))]
    node = ClutchSimNode(parameter_overrides=overrides)
    node.start()
    return node


def time_ticks_us(node: ClutchSimNode, ticks: int, times_us: list[float]) -> None:
    """Tick `node` `ticks` times; append each tick's wall time in us to `times_us`."""
    recorder, clock = node.recorder, time.perf_counter_ns
    for _ in range(ticks):
        start = clock()
        node.tick(1)
        if recorder is not None:
            recorder.write_pending()
        times_us.append((clock() - start) / 1000)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=100_000, help="per node")
    parser.add_argument("--rate", type=float, default=10_000.0, help="publish and step, Hz")
    args = parser.parse_args()
    rclpy.init()
    with tempfile.TemporaryDirectory() as work:
        nodes = {"plain": make_node(args.rate, None),
                 "recording": make_node(args.rate, Path(work) / "bag")}
        times_us: dict[str, list[float]] = {case: [] for case in nodes}
        settle_heap()
        for _ in range(max(1, args.ticks // BLOCK_TICKS)):
            for case, node in nodes.items():
                time_ticks_us(node, BLOCK_TICKS, times_us[case])
        for node in nodes.values():
            node.close_recording()
            node.destroy_node()
    rclpy.try_shutdown()
    print(f"node tick at {args.rate:g} Hz, {len(times_us['plain'])} ticks each:")
    medians = {}
    for case, times in times_us.items():
        times.sort()
        medians[case] = statistics.median(times)
        print(f"  {case:9}: median {medians[case]:5.1f} us, p99 "
              f"{times[int(0.99 * len(times))]:6.1f} us, longest {times[-1]:7.1f} us")
    print(f"  recording adds {medians['recording'] - medians['plain']:.1f} us per tick (medians)")


if __name__ == "__main__":
    main()
