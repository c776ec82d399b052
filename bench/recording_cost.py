"""What recording costs the realtime loop: the node plain and recording, side by side.

Run: python bench/recording_cost.py [--duration 60] [--rounds 3] [--fifo-prio 50]
                                    [--busy-wait-us 300] [--domain-id 96]

Per round, at 1 kHz publish (10 kHz step), one after another: the stall probe
(bench/stall_probe.py, the same loop doing nothing: what the machine takes), the plain node
and the recording node, each for --duration s after --warmup s. For each: whole periods
lost (overruns) in how many late ticks, and for the recording node how many of those came
right after a tick that finished a bag chunk (LoopHealth's overruns_after_chunk). Target:
the recording node loses no more periods than the plain node beyond the spread between
rounds.
"""

import argparse
import statistics
import tempfile
from pathlib import Path

from node_realtime import run_node

RATE_HZ = 1000.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per run")
    parser.add_argument("--warmup", type=float, default=2.0, help="seconds before measuring")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--fifo-prio", type=int, default=50,
                        help="SCHED_FIFO priority of every loop; 0: normal scheduling")
    parser.add_argument("--busy-wait-us", type=float, default=300.0,
                        help="sim.busy_wait of the node (and the probe's busy wait)")
    parser.add_argument("--domain-id", type=int, default=96,
                        help="first of the 3 consecutive ROS domain ids the runs use")
    args = parser.parse_args()
    lost: dict[str, list[int]] = {"probe": [], "plain": [], "recording": []}
    print(f"1 kHz, {args.rounds} rounds of {args.duration:g} s, SCHED_FIFO {args.fifo_prio}, "
          f"busy wait {args.busy_wait_us:g} us")
    with tempfile.TemporaryDirectory(prefix="clutch_bench_") as work:
        for round_number in range(args.rounds):
            probe = run_node(args, "probe", RATE_HZ, args.duration, args.domain_id)
            plain = run_node(args, "node", RATE_HZ, args.duration, args.domain_id + 1)
            recording = run_node(args, "node", RATE_HZ, args.duration, args.domain_id + 2,
                                 bag=Path(work) / f"round{round_number}")
            after_chunk = recording["statistics"]["overruns_after_chunk"]
            print(f"  round {round_number + 1}: probe {probe['overruns']} in "
                  f"{probe['late_ticks']}, plain {plain['overruns']} in {plain['late_ticks']}, "
                  f"recording {recording['overruns']} in {recording['late_ticks']} "
                  f"({after_chunk} right after a chunk finish, "
                  f"{recording['statistics']['late_ticks_after_chunk']} ticks); p99 plain "
                  f"{plain['p99_us']} us, recording {recording['p99_us']} us")
            for name, result in (("probe", probe), ("plain", plain), ("recording", recording)):
                lost[name].append(result["overruns"])
    spread = max(lost["plain"]) - min(lost["plain"])
    extra = statistics.median(lost["recording"]) - statistics.median(lost["plain"])
    print(f"median periods lost: probe {statistics.median(lost['probe']):g}, plain "
          f"{statistics.median(lost['plain']):g}, recording "
          f"{statistics.median(lost['recording']):g}; spread of the plain rounds {spread}")
    verdict = "meets" if extra <= spread else "MISSES"
    print(f"recording {verdict} the target: {extra:+g} periods against the plain node's spread "
          f"of {spread}")


if __name__ == "__main__":
    main()
