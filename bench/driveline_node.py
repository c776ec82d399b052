"""A driveline node in real time against the stall probe, side by side.

Run: python bench/driveline_node.py [--duration 30] [--rounds 3] [--fifo-prio 0]
                                    [--params config/drivelines/dct_hydraulic.yaml]
Each round runs the stall probe (bench/stall_probe.py: the same loop doing no work, no ROS)
and the product node with config/drivelines/dct.yaml (1 kHz publish, 10 kHz step, 4 shafts,
2 clutches, c1 locked on the first gear) or `--params` (e.g. a shipped transmission on the
general solver), nobody commanding, one after the other in
alternating order, each for `--duration` s after a warm-up, measured with the same code as
bench/node_realtime.py. Prints each round's lost periods and the medians; the target: the
node loses at most 1 % of its periods more than the probe.
"""

import argparse
import statistics
from pathlib import Path
from types import SimpleNamespace

from node_realtime import ROOT, run_node

DCT = ROOT / "config" / "drivelines" / "dct.yaml"
RATE_HZ = 1000.0
TARGET_EXTRA_SHARE = 0.01


def lost_share(result: dict) -> float:
    periods = result["ticks"] + result["overruns"]
    return result["overruns"] / periods if periods else 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=30.0, help="s per loop and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--warmup", type=float, default=3.0,
                        help="s each loop runs before it is measured (the node's imports take "
                             "1.5 s on a loaded VM)")
    parser.add_argument("--fifo-prio", type=int, default=0,
                        help="SCHED_FIFO priority of both loops; 0: normal scheduling")
    parser.add_argument("--domain-id", type=int, default=96)
    parser.add_argument("--params", type=Path, default=DCT,
                        help="the driveline's parameters file (default: the DCT)")
    args = parser.parse_args()
    options = SimpleNamespace(busy_wait_us=0.0, warmup=args.warmup, fifo_prio=args.fifo_prio,
                              latency_samples=0)
    shares = {"probe": [], "node": []}
    print(f"driveline node ({args.params.name}) at {RATE_HZ:g} Hz against the stall probe, "
          f"{args.rounds} rounds of {args.duration:g} s")
    for round_ in range(args.rounds):
        order = ("probe", "node") if round_ % 2 == 0 else ("node", "probe")
        line = []
        for kind in order:
            result = run_node(options, kind, RATE_HZ, args.duration, args.domain_id,
                              params_file=args.params if kind == "node" else None)
            shares[kind].append(lost_share(result))
            line.append(f"{kind} {result['overruns']} lost in {result['ticks']} ticks "
                        f"({100 * lost_share(result):.2f} %), CPU "
                        f"{100 * result['cpu_fraction']:.0f} %")
        print(f"  round {round_ + 1}: " + "; ".join(line))
    probe, node = (statistics.median(shares[k]) for k in ("probe", "node"))
    extra = node - probe
    verdict = "meets" if extra <= TARGET_EXTRA_SHARE else "MISSES"
    print(f"median periods lost: node {100 * node:.2f} %, probe {100 * probe:.2f} %, "
          f"node - probe {100 * extra:+.2f} % (target <= {100 * TARGET_EXTRA_SHARE:g} %): "
          f"{verdict}")


if __name__ == "__main__":
    main()
