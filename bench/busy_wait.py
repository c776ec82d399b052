"""What the realtime loop's busy wait buys a subscriber, and what it costs in CPU.

Run: python bench/busy_wait.py [--duration 10] [--rounds 3] [--busy-us 0 50 100 300]

At 1 kHz publish (10 kHz step), normal scheduling (the node's defaults), one after another
in every round: the node with each `sim.busy_wait` of --busy-us, and two bare rclpy nodes
publishing the same ten messages per tick (bench/bare_node.py): the obvious one (a steady
timer on the SingleThreadedExecutor) and the busy-waiting one (the node's loop scheme with
a 300 us busy wait). For each run, after --warmup s:
- CPU of the publishing process, % of a core (utime + stime from /proc);
- what a subscriber in another process sees: the deviation of each joint_states arrival
  interval from the period, p50 / p99 / max (this listener is this script in --listen mode);
- the publisher's own period deviation p99 (its loop statistics).
The report gives the median of the rounds per case, and each case's CPU against both bare
nodes. Target (issue): the node's CPU at most 1.3 x the obvious bare node's with the
default settings.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from array import array

from node_realtime import BENCH, ROOT, child_env, measured_run

NAMESPACE = "/bw"
RATE_HZ = 1000.0
CPU_TARGET_RATIO = 1.3


def node_command(busy_us: float) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
            f"__ns:={NAMESPACE}", "-p", "sim.mode:=realtime", "-p",
            f"sim.busy_wait:={busy_us * 1e-6}"]


def bare_command(scheme: list[str], warmup_s: float) -> list[str]:
    """A bare node that runs until SIGINT, measuring after the warm-up."""
    return [sys.executable, str(BENCH / "bare_node.py"), "--rate", str(RATE_HZ),
            "--duration", "0", "--warmup", str(warmup_s), "--namespace", NAMESPACE,
            "--fifo-prio", "0", *scheme]


BARE_OBVIOUS = ["--scheme", "timer", "--executor", "single"]
BARE_BUSY = ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us",
             "300", "--no-drain-at-tick"]


def listen(duration_s: float) -> None:
    """--listen: subscribe to joint_states for duration_s and print the arrival deviations."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    import msg_adapters.ros_env  # noqa: F401

    rclpy.init()
    node = rclpy.create_node("bench_arrival_listener")
    arrivals_ns = array("q")
    node.create_subscription(JointState, f"{NAMESPACE}/joint_states",
                             lambda _: arrivals_ns.append(time.monotonic_ns()),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    executor = EventsExecutor()
    executor.add_node(node)
    discovery_end_ns = time.monotonic_ns() + 20 * 10**9
    while not arrivals_ns and time.monotonic_ns() < discovery_end_ns:
        executor.spin_once(timeout_sec=0.05)  # discovery: the measurement starts after it
    del arrivals_ns[:]
    end_ns = time.monotonic_ns() + round(duration_s * 1e9)
    while time.monotonic_ns() < end_ns:
        executor.spin_once(timeout_sec=0.05)
    period_ns = round(1e9 / RATE_HZ)
    deviations_us = sorted(abs(b - a - period_ns) / 1000.0
                           for a, b in zip(arrivals_ns, arrivals_ns[1:], strict=False))
    count = len(deviations_us)
    report = {"messages": len(arrivals_ns)}
    if count:
        report.update(p50_us=deviations_us[count // 2],
                      p99_us=deviations_us[min(count - 1, int(0.99 * count))],
                      max_us=deviations_us[-1])
    print(json.dumps(report))
    executor.shutdown()
    rclpy.try_shutdown()


def run_case(command: list[str], is_node: bool, args, domain_id: int) -> dict:
    """Start the publisher, let it warm up, listen and measure its CPU for --duration s."""
    def listener():
        return subprocess.run(
            [sys.executable, str(BENCH / "busy_wait.py"), "--listen", "--duration",
             str(args.duration)], cwd=ROOT, env=child_env(domain_id), capture_output=True,
            text=True, timeout=args.duration + 60, check=False)

    cpu_fraction, listened, out, err = measured_run(command, domain_id, args.warmup, listener)
    seen = json.loads(listened.stdout.strip().splitlines()[-1])
    own = (json.loads(err.split("loop statistics ", 1)[1].splitlines()[0]) if is_node
           else json.loads(out.strip().splitlines()[-1]))
    return {"cpu_percent": 100.0 * cpu_fraction, "seen_p50_us": seen.get("p50_us"),
            "seen_p99_us": seen.get("p99_us"), "seen_max_us": seen.get("max_us"),
            "own_p99_us": own["period_deviation_p99_us"], "overruns": own["overruns"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--listen", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per run")
    parser.add_argument("--warmup", type=float, default=2.0, help="seconds before measuring")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--busy-us", type=float, nargs="+", default=[0.0, 50.0, 100.0, 300.0],
                        help="sim.busy_wait values to try, us")
    parser.add_argument("--domain-id", type=int, default=80,
                        help="first of the consecutive ROS domain ids the cases use")
    args = parser.parse_args()
    if args.listen:
        listen(args.duration)
        return
    cases = [("bare obvious (timer)", bare_command(BARE_OBVIOUS, args.warmup), False),
             ("bare busy-waiting 300 us", bare_command(BARE_BUSY, args.warmup), False),
             *((f"node sim.busy_wait {busy:g} us", node_command(busy), True)
               for busy in args.busy_us)]
    results: dict[str, list[dict]] = {name: [] for name, _, _ in cases}
    for _ in range(args.rounds):
        for index, (name, command, is_node) in enumerate(cases):
            results[name].append(run_case(command, is_node, args, args.domain_id + index))
    median = {name: {key: statistics.median(r[key] for r in runs if r[key] is not None)
                     for key in runs[0]} for name, runs in results.items()}
    obvious = median["bare obvious (timer)"]["cpu_percent"]
    busy = median["bare busy-waiting 300 us"]["cpu_percent"]
    print(f"1 kHz, normal scheduling, {args.rounds} rounds of {args.duration:g} s; medians")
    print(f"{'case':28} {'CPU %':>6} {'vs obvious':>10} {'vs busy':>8} {'seen p50':>9} "
          f"{'seen p99':>9} {'seen max':>9} {'own p99':>8} {'overruns':>8}")
    for name, m in median.items():
        print(f"{name:28} {m['cpu_percent']:6.1f} {m['cpu_percent'] / obvious:10.2f} "
              f"{m['cpu_percent'] / busy:8.2f} {m['seen_p50_us']:9.1f} {m['seen_p99_us']:9.1f} "
              f"{m['seen_max_us']:9.0f} {m['own_p99_us']:8.0f} {m['overruns']:8.0f}")
    for name, m in median.items():
        if name.startswith("node"):
            verdict = "meets" if m["cpu_percent"] <= CPU_TARGET_RATIO * obvious else "MISSES"
            print(f"{name} {verdict} the {CPU_TARGET_RATIO:g} x CPU target")


if __name__ == "__main__":
    main()
