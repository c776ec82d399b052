"""Wall time of one tick of the node's real-time loop, in-process: plain, recording, and with
three state impairments, truth published or not (issue 25's target).

Run: python bench/node_tick.py [--ticks 100000] [--rate 10000]
                               [--publish-rate 1000] [--step-rate 10000]
Two cases, one after the other; in each, four ClutchSimNodes (no executor, nobody
subscribed) tick --ticks times each, taking turns every BLOCK_TICKS ticks (the order
rotating every round) so that machine noise hits all alike:
- the node's operating point, publish --publish-rate and step --step-rate (the node's
  defaults, 1 kHz and 10 kHz): the case the impairments' target is judged on;
- publish rate = step rate = --rate, the case this script measured before impairments.
The nodes: plain; recording; impaired, with the three state impairments of
config/impairments/realistic_sensors.yaml (both speed sensors' bias, noise and quantisation,
the torque estimate held 10 periods and delayed DELAY_PERIODS periods of the case's publish
rate), truth not published; the same with impairments.publish_truth true. Each tick is
timed from the plant step to the state messages handed to the middleware and, when
recording, queued and written (``Recorder.write_pending``), as the loop does. Prints the
median and p99 tick of each and, against plain, the median of the per-block ratios (each
round's block medians: robust to the machine's slow drifts) beside the ratio of medians.
This is the work part of a period: the rest of it is the executor (`spin_once`) and the
busy-wait, see bench/node_realtime.py for the whole loop.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.parameter import Parameter

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.config.impairments import NAMES, PUBLISH_TRUTH
from clutch_sim.config.params_file import parameter_values, read_yaml
from clutch_sim.run.headless import settle_heap
from msg_adapters.node import ClutchSimNode

BLOCK_TICKS = 1000
REALISTIC = Path(__file__).resolve().parent.parent / "config/impairments/realistic_sensors.yaml"
# The file's state impairments (its fourth, force_link, is on a command nobody sends here).
STATE_IMPAIRMENTS = ("base_speed_sensor", "follower_speed_sensor", "torque_estimate")
DELAYED = "torque_estimate"
DELAY_PERIODS = 5  # the file's 5 ms at 1 kHz; whole periods at any publish rate
TARGET_RATIO = 1.10  # issue 25: three state impairments cost the tick at most 10 %
CASES = ("plain", "recording", "impaired", "impaired+truth")


def impairment_overrides(publish_rate_hz: float, publish_truth: bool) -> dict[str, object]:
    """The parameters of the three state impairments of realistic_sensors.yaml, the delay
    DELAY_PERIODS periods of `publish_rate_hz`."""
    values = parameter_values(read_yaml(REALISTIC, "impairments file"), REALISTIC)
    prefixes = tuple(f"impairments.{name}." for name in STATE_IMPAIRMENTS)
    overrides = {name: value for name, value in values.items() if name.startswith(prefixes)}
    missing = [name for name in STATE_IMPAIRMENTS if f"impairments.{name}.topic" not in values]
    if missing:
        raise SystemExit(f"{REALISTIC}: no impairment {', '.join(missing)}")
    overrides[NAMES] = list(STATE_IMPAIRMENTS)
    overrides[f"impairments.{DELAYED}.delay"] = DELAY_PERIODS / publish_rate_hz
    overrides[PUBLISH_TRUTH] = publish_truth
    return overrides


def make_node(case: str, publish_rate_hz: float, step_rate_hz: float,
              bag: Path) -> ClutchSimNode:
    """The node of `case` (CASES) ticking at the rates given; the recording one to `bag`."""
    values: dict[str, object] = {"sim.publish_rate": publish_rate_hz,
                                 "sim.step_rate": step_rate_hz}
    if case == "recording":
        values.update({"record.enabled": True, "record.path": str(bag)})
    elif case != "plain":
        values.update(impairment_overrides(publish_rate_hz, case == "impaired+truth"))
    node = ClutchSimNode(parameter_overrides=[Parameter(name, value=value)
                                              for name, value in values.items()])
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


def impairments_line(nodes: dict[str, ClutchSimNode]) -> str:
    """What the impaired nodes run, as their validated parameters say."""
    items = nodes["impaired"].params.impairments.items
    truth = {case: "yes" if nodes[case].params.impairments.publish_truth else "no"
             for case in ("impaired", "impaired+truth")}
    return (f"  impaired nodes: {', '.join(item.name for item in items)} (delays in periods "
            f"{', '.join(str(item.delay_periods) for item in items)}); publish_truth: "
            + ", ".join(f"{case} {answer}" for case, answer in truth.items()))


def run_case(publish_rate_hz: float, step_rate_hz: float,
             ticks: int) -> tuple[str, dict[str, list[list[float]]]]:
    """The impaired nodes' line (impairments_line) and each case's tick times in us, by
    block (round), the nodes side by side."""
    with tempfile.TemporaryDirectory() as work:
        nodes = {case: make_node(case, publish_rate_hz, step_rate_hz, Path(work) / "bag")
                 for case in CASES}
        described = impairments_line(nodes)
        blocks: dict[str, list[list[float]]] = {case: [] for case in CASES}
        settle_heap()
        for round_index in range(max(1, ticks // BLOCK_TICKS)):
            turn = round_index % len(CASES)
            for case in (*CASES[turn:], *CASES[:turn]):
                blocks[case].append([])
                time_ticks_us(nodes[case], BLOCK_TICKS, blocks[case][-1])
        for node in nodes.values():
            node.close_recording()
            node.destroy_node()
    return described, blocks


def versus(blocks: dict[str, list[list[float]]], case: str,
           base: str = "plain") -> tuple[float, float, float]:
    """`case` against `base`: (the median of the per-block ratios of medians, the ratio of
    the medians, the median of the per-block differences of medians in us)."""
    pairs = [(statistics.median(times), statistics.median(base_times))
             for times, base_times in zip(blocks[case], blocks[base], strict=True)]
    whole = [statistics.median(sum(blocks[c], [])) for c in (case, base)]
    return (statistics.median(a / b for a, b in pairs), whole[0] / whole[1],
            statistics.median(a - b for a, b in pairs))


def report(title: str, described: str, blocks: dict[str, list[list[float]]]) -> None:
    """Print one case's figures."""
    print(f"{title}, {sum(map(len, blocks['plain']))} ticks each in blocks of {BLOCK_TICKS}:")
    print(described)
    for case, case_blocks in blocks.items():
        times = sorted(sum(case_blocks, []))
        print(f"  {case:14}: median {statistics.median(times):5.1f} us, p99 "
              f"{times[int(0.99 * len(times))]:6.1f} us, longest {times[-1]:7.1f} us")
    for case, base in (("recording", "plain"), ("impaired", "plain"),
                       ("impaired+truth", "plain"), ("impaired+truth", "impaired")):
        per_block, whole, extra_us = versus(blocks, case, base)
        print(f"  {case} / {base}: {per_block:.3f} (median of per-block ratios), {whole:.3f} "
              f"(ratio of medians); {extra_us:+.1f} us per tick (median of per-block "
              "differences)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=100_000, help="per node and case")
    parser.add_argument("--rate", type=float, default=10_000.0,
                        help="publish and step of the second case, Hz")
    parser.add_argument("--publish-rate", type=float, default=1_000.0,
                        help="publish rate of the first case (the target's), Hz")
    parser.add_argument("--step-rate", type=float, default=10_000.0,
                        help="step rate of the first case (the target's), Hz")
    args = parser.parse_args()
    rclpy.init()
    judged_line, judged = run_case(args.publish_rate, args.step_rate, args.ticks)
    same_rate = run_case(args.rate, args.rate, args.ticks)
    rclpy.try_shutdown()
    report(f"node tick, publish {args.publish_rate:g} Hz, step {args.step_rate:g} Hz",
           judged_line, judged)
    report(f"node tick at {args.rate:g} Hz (publish = step)", *same_rate)
    at = f"at publish {args.publish_rate:g} Hz, step {args.step_rate:g} Hz"
    per_block, _, extra_us = versus(judged, "impaired")
    verdict = "meets" if per_block <= TARGET_RATIO else "MISSES"
    print(f"three state impairments, truth not published, {verdict} the <= "
          f"{TARGET_RATIO - 1:.0%} target {at}: ratio {per_block:.3f} (median of per-block "
          f"ratios), {extra_us:+.1f} us per tick")
    truth_ratio, _, truth_us = versus(judged, "impaired+truth", "impaired")
    print(f"impairments.publish_truth adds {truth_us:+.1f} us per tick {at}: ratio "
          f"{truth_ratio:.3f} to impaired, {versus(judged, 'impaired+truth')[0]:.3f} to plain")


if __name__ == "__main__":
    main()
