"""The clutch_sim node in real time against a bare rclpy node, side by side in one run.

Run: python bench/node_realtime.py [--duration 60] [--record] [--sweep 1000 2000 ...] [--trials 3]
     [--warmup 2] [--fifo-prio 50] [--busy-wait-us 300] [--latency-samples 1000] [--domain-id 90]

1. 1 kHz publish (10 kHz step) for --duration s: the bare node (bench/bare_node.py, same 10
   messages per tick, same EventsExecutor loop), the product node and the stall probe
   (bench/stall_probe.py: the same loop with no work and no ROS) one after the other:
   overruns (whole periods lost) and late ticks (ticks that lost any), counted alike for all
   three, p99 deviation of each node's own publish period, CPU (from /proc, after --warmup
   s). Targets: no overrun, p99 <= 100 us, CPU <= 1.3 x the bare node's.
2. Highest publish rate each node sustains, --trials rounds of --sweep-duration s per rate
   (the step rate the smallest multiple of it >= 10 kHz). Target: >= 80 % of the bare node's.
   This VM stops every process for > 1 ms several times a minute, so no rate runs free of
   overruns; the probe, run in the same rounds, measures the periods the machine alone takes.
   A rate counts as sustained when the loop's median share of lost periods exceeds the
   probe's by at most NOISE_OVERRUNS, and every lower rate passed too.
3. Command latency: a probe process publishes normal_force and waits for the first
   applied_normal_force that carries it, against both nodes, and the bare echo round trip
   (bench/echo_node.py). Target: node p50 <= echo p50 + one publish period.
With --record the product node records its run to a bag (recording must not cost the
deadline). Each run uses its own ROS_DOMAIN_ID, from --domain-id to --domain-id + 5.
All three loops run in SCHED_FIFO at --fifo-prio (0: normal scheduling, e.g. for a smoke test).
"""

import argparse
import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from msg_adapters.realtime_loop import guard_window_ns

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")
STEP_RATE_HZ = 10_000.0
# Share of periods a loop may lose beyond the probe's and still count as keeping up: the
# rounds of one loop at one rate differ by up to about 1 % of periods on this VM (the node
# at 4 kHz: 0.15 to 1.4 %), while a loop that cannot keep up loses several % and more.
NOISE_OVERRUNS = 0.01


def child_env(domain_id: int) -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(domain_id), "PYTHONPATH": str(ROOT),
            "PYTHONUNBUFFERED": "1"}


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_PER_S  # utime + stime


def busy_wait_ns(rate_hz: float, busy_wait_us: float) -> int:
    """The busy-waited end of a period, as the product node takes its sim.busy_wait."""
    return min(round(busy_wait_us * 1000), guard_window_ns(round(1e9 / rate_hz)))


def product_command(rate_hz: float, bag: Path | None, fifo_priority: int,
                    busy_wait_us: float, params_file: Path | None = None) -> list[str]:
    command = [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
               "__ns:=/bench_node", "-p", "sim.mode:=realtime", "-p",
               f"sim.publish_rate:={rate_hz}", "-p",
               f"sim.step_rate:={rate_hz * math.ceil(STEP_RATE_HZ / rate_hz)}", "-p",
               f"sim.realtime_priority:={fifo_priority}", "-p",
               f"sim.busy_wait:={busy_wait_us * 1e-6}"]
    if bag is not None:
        command += ["-p", "record.enabled:=true", "-p", f"record.path:={bag}"]
    if params_file is not None:
        command += ["--params-file", str(params_file)]
    return command


def bare_command(rate_hz: float, duration_s: float, warmup_s: float,
                 fifo_priority: int, busy_wait_us: float) -> list[str]:
    guard_us = str(guard_window_ns(round(1e9 / rate_hz)) / 1000)  # the product's rules
    busy_us = str(busy_wait_ns(rate_hz, busy_wait_us) / 1000)
    return [sys.executable, str(BENCH / "bare_node.py"), "--rate", str(rate_hz),
            "--duration", str(duration_s + warmup_s + 5.0), "--warmup", str(warmup_s),
            "--namespace", "/bench_node", "--scheme", "loop", "--executor", "events",
            "--guard-us", guard_us, "--busy-us", busy_us, "--no-drain-at-tick", "--fifo-prio",
            str(fifo_priority)]


def probe_command(rate_hz: float, warmup_s: float, fifo_priority: int,
                  busy_wait_us: float) -> list[str]:
    """The probe sleeps, then busy-waits the same end of the period as the node."""
    busy_us = str(busy_wait_ns(rate_hz, busy_wait_us) / 1000)
    return [sys.executable, str(BENCH / "stall_probe.py"), "--rate", str(rate_hz),
            "--duration", "1e6", "--warmup", str(warmup_s), "--guard-us", busy_us,
            "--fifo-prio", str(fifo_priority)]


def measured_run(command: list[str], domain_id: int, warmup_s: float, during):
    """Start `command`, let it warm up, call `during()` while measuring the process's CPU,
    then stop it with SIGINT (a kill if it does not exit). Returns (CPU as a fraction of a
    core, what during() returned, its stdout, its stderr)."""
    process = subprocess.Popen(command, cwd=ROOT, env=child_env(domain_id),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(warmup_s)
        cpu_start, wall_start = cpu_seconds(process.pid), time.monotonic()
        result = during()
        cpu_s, wall_s = cpu_seconds(process.pid) - cpu_start, time.monotonic() - wall_start
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return cpu_s / wall_s, result, out, err


def run_node(args, kind: str, rate_hz: float, duration_s: float, domain_id: int,
             bag: Path | None = None, probe: bool = False,
             params_file: Path | None = None) -> dict:
    """Start one loop ("bare", "node" or the stall "probe"), measure its CPU over
    `duration_s` after the warm-up of `args.warmup` s (optionally with the latency probe
    running against it), stop it with SIGINT and collect its statistics: overruns (whole
    periods lost) and late_ticks (ticks that lost any), counted alike for all three."""
    busy = args.busy_wait_us
    command = {"node": lambda: product_command(rate_hz, bag, args.fifo_prio, busy,
                                               params_file),
               "bare": lambda: bare_command(rate_hz, duration_s, args.warmup, args.fifo_prio,
                                            busy),
               "probe": lambda: probe_command(rate_hz, args.warmup, args.fifo_prio, busy)}[kind]()

    def during():
        start = time.monotonic()
        latency = (_probe("cmd", domain_id, "/bench_node", args.latency_samples) if probe
                   else None)
        time.sleep(max(0.0, duration_s - (time.monotonic() - start)))
        return latency

    cpu_fraction, latency, out, err = measured_run(command, domain_id, args.warmup, during)
    result = {"cpu_fraction": cpu_fraction, "latency": latency}
    # All three count with clutch_sim.run.loop_health: the node logs its statistics, the
    # bare node and the probe print them.
    if kind == "node":
        match = re.search(r"loop statistics (\{.*\})", err)
        if not match:
            raise RuntimeError(f"no loop statistics from the node:\n{err[-2000:]}")
        stats = json.loads(match.group(1))
    else:
        stats = json.loads(out.strip().splitlines()[-1])
    result.update(overruns=stats["overruns"], late_ticks=stats["late_ticks"],
                  p99_us=stats["period_deviation_p99_us"], ticks=stats["ticks"],
                  statistics=stats)
    return result


def _probe(mode: str, domain_id: int, namespace: str, samples: int) -> dict:
    command = [sys.executable, str(BENCH / "latency_probe.py"), "--mode", mode, "--samples",
               str(samples), "--namespace", namespace]
    done = subprocess.run(command, cwd=ROOT, env=child_env(domain_id), capture_output=True,
                          text=True, timeout=300, check=False)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    return {"median_us": report.get("median_us"), "p99_us": report.get("p99_us")}


def echo_round_trip(domain_id: int, samples: int) -> dict:
    echo = subprocess.Popen([sys.executable, str(BENCH / "echo_node.py")], cwd=ROOT,
                            env=child_env(domain_id), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        return _probe("rtt", domain_id, "", samples)
    finally:
        echo.send_signal(signal.SIGINT)
        try:
            echo.wait(timeout=10)
        except subprocess.TimeoutExpired:
            echo.kill()


def _overrun_text(result: dict) -> str:
    return f"overruns {result['overruns']:4} in {result['late_ticks']:3} late ticks"


def sweep(args, bag) -> None:
    """Each rate: `--trials` rounds of bare, node and probe, one after the other; the median
    over the rounds of each loop's lost periods as a fraction of its ticks."""
    kinds = ("bare", "node", "probe")
    sustained, failed = {"bare": 0.0, "node": 0.0}, set()
    for rate in sorted(args.sweep):
        fractions = {kind: [] for kind in kinds}
        for trial in range(args.trials):
            for index, kind in enumerate(kinds):
                result = run_node(args, kind, rate, args.sweep_duration,
                                  args.domain_id + 3 + index,
                                  bag(f"sweep{rate:g}_{trial}") if kind == "node" else None)
                fractions[kind].append(result["overruns"] / max(1, result["ticks"]))
                print(f"  {rate:6g} Hz {kind:5} {_overrun_text(result)}  p99 "
                      f"{result['p99_us']:7.1f} us  CPU {100 * result['cpu_fraction']:5.1f} %")
        medians = {kind: statistics.median(values) for kind, values in fractions.items()}
        print(f"  {rate:6g} Hz median lost periods: " + ", ".join(
            f"{kind} {100 * medians[kind]:.3f} %" for kind in kinds))
        for kind in ("bare", "node"):  # sustained: this rate and every lower one passed
            if kind not in failed and medians[kind] - medians["probe"] <= NOISE_OVERRUNS:
                sustained[kind] = rate
            else:
                failed.add(kind)
    ratio = sustained["node"] / sustained["bare"] if sustained["bare"] else 0.0
    print(f"  highest rate losing at most {100 * NOISE_OVERRUNS:g} % of periods more than the "
          f"probe: bare {sustained['bare']:g} Hz, node {sustained['node']:g} Hz = "
          f"{100 * ratio:.0f} % (target >= 80 %)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="s at 1 kHz per loop")
    parser.add_argument("--record", action="store_true", help="the product node records")
    parser.add_argument("--sweep", type=float, nargs="*",
                        default=[1000, 2000, 4000, 6000, 8000, 10000, 12000, 15000],
                        help="publish rates for the highest-rate search, Hz")
    parser.add_argument("--sweep-duration", type=float, default=10.0)
    parser.add_argument("--trials", type=int, default=3, help="rounds per sweep rate")
    parser.add_argument("--domain-id", type=int, default=90,
                        help="first of the 6 consecutive ROS domain ids the runs use")
    parser.add_argument("--warmup", type=float, default=2.0,
                        help="s each loop runs before it is measured")
    parser.add_argument("--fifo-prio", type=int, default=50,
                        help="SCHED_FIFO priority of all three loops; 0: normal scheduling")
    parser.add_argument("--busy-wait-us", type=float, default=300.0,
                        help="sim.busy_wait of the node, the same for the bare node and the "
                             "probe (default 300 us: a test rig's setting, which the earlier "
                             "figures used; the node's default is 0)")
    parser.add_argument("--latency-samples", type=int, default=1000,
                        help="commands (and echo pings) the latency probe times per run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="clutch_bench_") as work:  # the bags, if recorded
        measure(args, Path(work))


def measure(args, work: Path) -> None:
    """Steps 1 and 3 at 1 kHz, then the sweep (step 2), printing the report."""

    def bag(name: str) -> Path | None:
        return work / name if args.record else None

    period_us = 1000.0
    print(f"1 kHz for {args.duration:g} s each{' (node recording)' if args.record else ''}")
    bare = run_node(args, "bare", 1000.0, args.duration, args.domain_id, probe=True)
    node = run_node(args, "node", 1000.0, args.duration, args.domain_id + 1, bag("run1k"),
                    probe=True)
    probe = run_node(args, "probe", 1000.0, args.duration, args.domain_id + 2)
    echo = echo_round_trip(args.domain_id + 2, args.latency_samples)
    for name, result in (("bare", bare), ("node", node)):
        print(f"  {name:5} {_overrun_text(result)}  period deviation p99 "
              f"{result['p99_us']:6.1f} us  CPU {100 * result['cpu_fraction']:5.1f} % of a core"
              f"  command latency p50 {result['latency']['median_us']:7.1f} us "
              f"p99 {result['latency']['p99_us']:7.1f} us")
    print(f"  probe {_overrun_text(probe)}  period deviation p99 {probe['p99_us']:6.1f} us  (the "
          "same loop with no work and no ROS)")
    print(f"  echo round trip p50 {echo['median_us']:.1f} us, p99 {echo['p99_us']:.1f} us")
    cpu_ratio = node["cpu_fraction"] / bare["cpu_fraction"]
    latency_margin = node["latency"]["median_us"] - echo["median_us"]
    print(f"  CPU ratio node / bare {cpu_ratio:.2f} (target <= 1.3); node latency p50 - echo "
          f"p50 = {latency_margin:.0f} us (target <= {period_us:.0f})")
    print(f"  verdict: overruns {'ok' if node['overruns'] == 0 else 'MISS'}, p99 "
          f"{'ok' if node['p99_us'] <= 100 else 'MISS'}, CPU "
          f"{'ok' if cpu_ratio <= 1.3 else 'MISS'}, latency "
          f"{'ok' if latency_margin <= period_us else 'MISS'}")
    if args.sweep:
        sweep(args, bag)


if __name__ == "__main__":
    main()
