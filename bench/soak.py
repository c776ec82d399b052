"""Soak of the realtime node: memory, CPU and a complete bag over a long recorded run.

Run: python bench/soak.py [--duration 600] [--warmup 30] [--rate 1000] [--domain-id 70]
     [--keep-bag DIR]

The node (`python -m msg_adapters.node`, namespace /soak) runs in realtime mode at --rate Hz
publish (step rate the smallest multiple of it >= 10 kHz: 10 kHz at the default 1 kHz),
recording to a bag, in normal scheduling, for --duration s, while a controller process (this
script with --controller: a plain rclpy publisher, apart so that it shares no GIL with the
measuring) publishes at 100 Hz, reliable QoS: drive_torque 20 N m, and normal_force 1500 N
for 0.5 s, then 0 N for 0.5 s, every second. --duration counts from the controller's start
(once its publishers matched the node's subscriptions); the first --warmup s of it are not
measured.

The plant: the defaults of config/cone_clutch.yaml (J_B = 0.1, J_F = 0.2 kg m^2, kK 0.3,
kS 0.35, thermal mass C = 50 J/K, r_eff = 0.3046 m, so at 1500 N tau_K = 137.1 N m and
tau_S = 159.9 N m) with initial.base_speed 200 rad/s, plant.follower_damping
b_F = 0.1 N m s/rad and thermal.ambient_conductance G = 5 W/K. The damping keeps the speeds
bounded for any duration: without it 20 N m would spin the locked pair up by 66.7 rad/s every
second, to 40,000 rad/s after 10 minutes and to limits.max_speed (1e5 rad/s) after 25.
The steady state is a periodic cycle. Over a cycle the follower's angular momentum returns to
its value, so its mean speed is tau_drive / b_F = 200 rad/s. Released, the base gains
20 / 0.1 * 0.5 = 100 rad/s while the follower decays with J_F / b_F = 2 s; so each engagement
starts at a slip of -147 rad/s, slips for 84 ms and locks (and holds: the constraint torque,
about 20 N m, is far below tau_S) until the release. The friction work of an engagement,
tau_K times the integral of the slip, is E = 843 J, so the clutch settles at a mean of
T_amb + E / (G * 1 s) = 300 + 168.5 = 468.5 K, swinging from 460.7 to 476.1 K within a cycle,
with the time constant C / G = 10 s (within 1 % of the way there after 46 s); the speeds
stay within 166 and 314 rad/s. (The slip, its duration, E and the swing are the plant's own
figures: clutch_sim.run.session.Session run headless with this cycle for 200 s.) Nothing
comes near limits.max_speed (1e5 rad/s) or limits.max_temperature (5000 K), however long
the run.

Targets, each printed on a line ending "meets" or "MISSES":
- memory: the node's resident set (VmRSS, /proc/<pid>/status), sampled every second, grows by
  at most 5 MB (10^6 bytes) from the end of the warm-up to the end of the run;
- stops cleanly: after SIGINT the node exits with code 0 within 5 s;
- every tick is in the bag: the bag's <ns>/joint_states messages (read with rosbags) number
  the loop's ticks (from the node's "loop statistics" log line) + 1. The node publishes and
  records the state at t = 0 when it starts (ClutchSimNode.__init__), before its loop runs;
  the loop counts only its own ticks. A catch-up tick after an overrun advances several
  periods but publishes once, so the count does not include the overruns; instead the last
  stamp is (ticks + overruns - behind) periods, behind being the periods the loop still owes
  at the end (its behind_wall_time_ms);
- stamps: the joint_states header stamps strictly increase, from 0 to that last stamp;
- the bag reads back: every message of every topic deserialises with rosbags, and the counts
  per topic and in total equal those of its metadata.yaml.
Also printed: the node's CPU (utime + stime, /proc/<pid>/stat, over the run after the
warm-up) as % of a core, the loop's overruns, late ticks and worst lateness, and from the
bag the fastest shaft and the last and highest temperature (against the steady state above).

The script exits 0 when a target is missed (the report says so) and 1 for a broken run: the
node or the controller died or did not start, the node printed no loop statistics or was
killed, the bag does not open or breaks off. --domain-id is the ROS domain of the node and
the controller: by default ROS_DOMAIN_ID if set, else 70. Without --keep-bag the bag goes to
a temporary directory that is removed at the end.
"""

import argparse
import ctypes
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from rosbags.highlevel import AnyReader

ROOT = Path(__file__).resolve().parents[1]
NAMESPACE = "/soak"
CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")
STEP_RATE_HZ = 10_000.0
SAMPLE_INTERVAL_S = 1.0
# The plant and the controller's cycle (see the docstring for the steady state they reach).
PLANT = {"initial.base_speed": 200.0, "plant.follower_damping": 0.1,
         "thermal.ambient_conductance": 5.0}
CONTROL_RATE_HZ = 100.0
ENGAGE_FORCE_N = 1500.0
DRIVE_TORQUE_NM = 20.0
CYCLE_S, ENGAGED_S = 1.0, 0.5
# Targets and time limits.
RSS_GROWTH_LIMIT_MB = 5.0
STOP_LIMIT_S = 5.0  # the node exits 0 within this after SIGINT
KILL_AFTER_S = 30.0  # then it is killed: a broken run
START_LIMIT_S = 30.0  # node and controller each start within this
CONTROLLER_SPARE_S = 120.0  # the controller stops on its own this long after --duration

_PR_SET_PDEATHSIG = 1


class BrokenRun(Exception):
    """The run cannot be judged: exit code 1."""


def _env(domain_id: int) -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(domain_id), "PYTHONPATH": str(ROOT),
            "PYTHONUNBUFFERED": "1"}


def _die_with_parent() -> None:
    """In the child before exec: SIGKILL when this script's process ends, however it ends."""
    ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def _start(command: list[str], domain_id: int, log: Path) -> subprocess.Popen:
    """A child with stdout and stderr in the file `log` (a pipe left unread for minutes could
    fill up and block the child)."""
    with open(log, "wb") as out:
        return subprocess.Popen(command, cwd=ROOT, env=_env(domain_id), stdin=subprocess.DEVNULL,
                                stdout=out, stderr=subprocess.STDOUT,
                                preexec_fn=_die_with_parent)


def _end(process: subprocess.Popen | None) -> None:
    """Kill the child if it still runs (every way out of the script passes here)."""
    if process is not None and process.poll() is None:
        process.kill()
        process.wait(timeout=10)


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise BrokenRun(f"no VmRSS in /proc/{pid}/status")


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_PER_S  # utime + stime


def _mb(kb: float) -> float:
    return kb * 1024 / 1e6


def _tail(log: Path, lines: int = 20) -> str:
    return "\n".join(log.read_text(errors="replace").splitlines()[-lines:])


def _wait_for_line(process: subprocess.Popen, log: Path, pattern: str, what: str) -> None:
    deadline = time.monotonic() + START_LIMIT_S
    while not re.search(pattern, log.read_text(errors="replace"), re.MULTILINE):
        if process.poll() is not None:
            raise BrokenRun(f"{what} exited with code {process.returncode} before it was "
                            f"ready:\n{_tail(log)}")
        if time.monotonic() > deadline:
            raise BrokenRun(f"{what} not ready within {START_LIMIT_S:g} s:\n{_tail(log)}")
        time.sleep(0.05)


# The controller process ---------------------------------------------------------------------
def controller(seconds: float) -> int:
    """Publish the engage / release cycle and the drive torque at CONTROL_RATE_HZ on an
    absolute steady-clock schedule, for `seconds` or until SIGINT / SIGTERM."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64

    import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)

    stop = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = rclpy.create_node("soak_controller")
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    force = node.create_publisher(Float64, f"{NAMESPACE}/normal_force", reliable)
    drive = node.create_publisher(Float64, f"{NAMESPACE}/drive_torque", reliable)
    deadline = time.monotonic() + START_LIMIT_S
    while not (force.get_subscription_count() and drive.get_subscription_count()):
        if stop or time.monotonic() > deadline:
            print("controller: no node subscribed", flush=True)
            return 2
        time.sleep(0.01)
    print("controller ready", flush=True)
    period_ns = round(1e9 / CONTROL_RATE_HZ)
    start_ns, count = time.monotonic_ns(), 0
    while not stop and count * period_ns < seconds * 1e9:
        phase_s = (count * period_ns * 1e-9) % CYCLE_S
        force.publish(Float64(data=ENGAGE_FORCE_N if phase_s < ENGAGED_S else 0.0))
        drive.publish(Float64(data=DRIVE_TORQUE_NM))
        count += 1
        delay_ns = start_ns + count * period_ns - time.monotonic_ns()
        if delay_ns > 0:
            time.sleep(delay_ns * 1e-9)
    print(f"controller published {count} times", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# The run ------------------------------------------------------------------------------------
def node_command(rate_hz: float, bag: Path) -> list[str]:
    command = [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
               f"__ns:={NAMESPACE}", "-p", "sim.mode:=realtime", "-p",
               f"sim.publish_rate:={rate_hz}", "-p",
               f"sim.step_rate:={rate_hz * math.ceil(STEP_RATE_HZ / rate_hz)}",
               "-p", "record.enabled:=true", "-p", f"record.path:={bag}"]
    for name, value in PLANT.items():
        command += ["-p", f"{name}:={value}"]
    return command


def soak(args, work: Path, bag: Path) -> dict:
    """Start the node, then the controller; sample the node's RSS every second for
    --duration s; stop the node with SIGINT, then the controller. Returns the samples, the
    CPU after the warm-up, the stop and the node's loop statistics."""
    node_log, controller_log = work / "node.log", work / "controller.log"
    node = control = None
    try:
        node = _start(node_command(args.rate, bag), args.domain_id, node_log)
        _wait_for_line(node, node_log, r"running in realtime mode", "the node")
        control = _start([sys.executable, str(Path(__file__).resolve()), "--controller",
                          str(args.duration + CONTROLLER_SPARE_S)], args.domain_id,
                         controller_log)
        _wait_for_line(control, controller_log, r"^controller ready$", "the controller")
        start = time.monotonic()
        # Sample every second, at the end of the warm-up and at the end of the run.
        times = sorted({*(k * SAMPLE_INTERVAL_S for k in range(int(args.duration) + 1)),
                        args.warmup, args.duration})
        samples, cpu_warm, warm_index = [], None, 0
        for due_s in times:
            time.sleep(max(0.0, start + due_s - time.monotonic()))
            for process, what, log in ((node, "the node", node_log),
                                       (control, "the controller", controller_log)):
                if process.poll() is not None:
                    raise BrokenRun(f"{what} had exited with code {process.returncode} when "
                                    f"sampled {time.monotonic() - start:.1f} s into the run:"
                                    f"\n{_tail(log)}")
            samples.append((due_s, _rss_kb(node.pid)))  # (s into the run, kB)
            if due_s == args.warmup:
                cpu_warm, warm_index = (_cpu_s(node.pid), time.monotonic()), len(samples) - 1
        cpu_fraction = (_cpu_s(node.pid) - cpu_warm[0]) / (time.monotonic() - cpu_warm[1])
        stop_start = time.monotonic()
        node.send_signal(signal.SIGINT)
        try:
            node_code = node.wait(timeout=KILL_AFTER_S)
        except subprocess.TimeoutExpired as error:
            raise BrokenRun(f"the node did not exit within {KILL_AFTER_S:g} s of SIGINT and "
                            f"was killed:\n{_tail(node_log)}") from error
        stop_s = time.monotonic() - stop_start
        control.send_signal(signal.SIGINT)
        try:
            control.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass  # killed below; the node's figures are all in
    finally:
        _end(node)
        _end(control)
    match = re.search(r"loop statistics (\{.*\})", node_log.read_text(errors="replace"))
    if not match:
        raise BrokenRun(f"no loop statistics from the node:\n{_tail(node_log)}")
    return {"samples": samples, "warm_index": warm_index, "cpu_fraction": cpu_fraction,
            "stop_s": stop_s, "node_code": node_code, "stats": json.loads(match.group(1))}


# The bag ------------------------------------------------------------------------------------
def read_bag(bag: Path) -> dict:
    """Deserialise every message with rosbags: counts per topic, failures, the stamps of the
    joint_states messages (ns), and what shows the cycle ran: the fastest shaft, the last and
    the highest temperature."""
    info_path = bag / "metadata.yaml"
    if not info_path.is_file():
        raise BrokenRun(f"the bag {bag} has no metadata.yaml (not closed)")
    info = yaml.safe_load(info_path.read_text())["rosbag2_bagfile_information"]
    counts, failures, stamps, start = {}, 0, [], time.monotonic()
    joint_states, temperature = f"{NAMESPACE}/joint_states", f"{NAMESPACE}/temperature"
    fastest, last_c, hottest_c = 0.0, math.nan, -math.inf
    try:
        with AnyReader([bag]) as reader:
            for connection, _, raw in reader.messages():
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
                try:
                    message = reader.deserialize(raw, connection.msgtype)
                except Exception:  # rosbags raises various errors on a bad message
                    failures += 1
                    continue
                if connection.topic == joint_states:
                    stamp = message.header.stamp
                    stamps.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
                    fastest = max(fastest, *(abs(speed) for speed in message.velocity))
                elif connection.topic == temperature:
                    last_c = message.temperature
                    hottest_c = max(hottest_c, last_c)
    except Exception as error:  # the file does not open or breaks off
        raise BrokenRun(f"rosbags cannot read {bag}: {type(error).__name__}: {error}") from error
    listed = {entry["topic_metadata"]["name"]: entry["message_count"]
              for entry in info["topics_with_message_count"]}
    return {"counts": counts, "failures": failures, "stamps": stamps, "listed": listed,
            "listed_total": info["message_count"], "joint_states": joint_states,
            "read_s": time.monotonic() - start, "fastest": fastest,
            "last_k": last_c + 273.15, "hottest_k": hottest_c + 273.15,
            "bytes": sum(p.stat().st_size for p in bag.iterdir())}


# The report ---------------------------------------------------------------------------------
def _verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


def report(args, run: dict, bag: dict) -> int:
    """Print the figures and one line per target; returns the number of targets missed."""
    samples, stats = run["samples"], run["stats"]
    period_ns = round(1e9 / args.rate)
    missed = 0

    def target(text: str, ok: bool) -> None:
        nonlocal missed
        missed += not ok
        print(f"  {text}: {_verdict(ok)}")

    # Memory: the sample at the end of the warm-up against the last one, before SIGINT.
    warm_index = run["warm_index"]
    warm_t, warm_kb = samples[warm_index]
    end_t, end_kb = samples[-1]
    max_t, max_kb = max(samples, key=lambda sample: sample[1])
    growth_mb = _mb(end_kb - warm_kb)
    after = samples[warm_index:]
    slope = _slope_mb_per_h(after)
    print(f"memory (VmRSS, every {SAMPLE_INTERVAL_S:g} s): {_mb(warm_kb):.1f} MB at the end of "
          f"the warm-up ({warm_t:g} s), {_mb(end_kb):.1f} MB at the end ({end_t:g} s), "
          f"max {_mb(max_kb):.1f} MB ({max_t:g} s); trend after the warm-up "
          f"{slope:+.2f} MB/h")
    target(f"memory growth after the warm-up {growth_mb:+.2f} MB (target <= "
           f"{RSS_GROWTH_LIMIT_MB:g} MB)", growth_mb <= RSS_GROWTH_LIMIT_MB)
    print(f"CPU after the warm-up: {100 * run['cpu_fraction']:.1f} % of a core")
    print(f"loop: {stats['ticks']} ticks, overruns {stats['overruns']} in "
          f"{stats['late_ticks']} late ticks, worst lateness {stats['worst_lateness_us']:.0f} us"
          f", behind wall time at the end {stats['behind_wall_time_ms']:g} ms")
    target(f"stops cleanly: exit code {run['node_code']} {run['stop_s']:.2f} s after SIGINT "
           f"(target 0 within {STOP_LIMIT_S:g} s)",
           run["node_code"] == 0 and run["stop_s"] <= STOP_LIMIT_S)

    # The bag.
    count = bag["counts"].get(bag["joint_states"], 0)
    total = sum(bag["counts"].values())
    print(f"bag: {total} messages in {len(bag['counts'])} topics, {bag['bytes'] / 1e6:.1f} MB, "
          f"read back with rosbags in {bag['read_s']:.1f} s")
    print(f"plant: fastest shaft {bag['fastest']:.0f} rad/s, temperature {bag['last_k']:.1f} K "
          f"at the end, {bag['hottest_k']:.1f} K at the highest; "
          f"{bag['counts'].get(f'{NAMESPACE}/normal_force', 0)} normal_force commands")
    target(f"every tick in the bag: {count} {bag['joint_states']} messages, ticks + 1 = "
           f"{stats['ticks'] + 1} (the t = 0 state, published before the loop)",
           count == stats["ticks"] + 1)
    stamps = bag["stamps"]
    increasing = all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    behind = round(stats["behind_wall_time_ms"] * 1e6 / period_ns)
    periods = stats["ticks"] + stats["overruns"] - behind
    last_ns = stamps[-1] if stamps else -1
    target(f"stamps strictly increase{'' if increasing else ' (they do not)'}, from "
           f"{(stamps[0] if stamps else -1) * 1e-9:g} s to {last_ns * 1e-9:.6f} s = "
           f"{periods} periods (ticks + overruns - behind {behind})",
           increasing and bool(stamps) and stamps[0] == 0
           and abs(last_ns - periods * 1e9 / args.rate) < 1000)
    # metadata.yaml lists every topic of the bag, also those without messages.
    topics_match = (set(bag["counts"]) <= set(bag["listed"]) and total == bag["listed_total"]
                    and all(bag["counts"].get(topic, 0) == listed
                            for topic, listed in bag["listed"].items()))
    target(f"bag reads back: {total - bag['failures']} of {total} messages deserialise; "
           f"metadata.yaml lists {bag['listed_total']}"
           f"{'' if topics_match else ' (the counts per topic differ)'}",
           not bag["failures"] and topics_match)
    return missed


def _slope_mb_per_h(samples: list[tuple[float, int]]) -> float:
    """Least-squares slope of the RSS samples, MB per hour (0 for fewer than two)."""
    if len(samples) < 2:
        return 0.0
    mean_t = sum(t for t, _ in samples) / len(samples)
    mean_kb = sum(kb for _, kb in samples) / len(samples)
    spread = sum((t - mean_t) ** 2 for t, _ in samples)
    covariance = sum((t - mean_t) * (kb - mean_kb) for t, kb in samples)
    return _mb(covariance / spread) * 3600 if spread else 0.0


def main() -> int:
    if sys.argv[1:2] == ["--controller"]:
        return controller(float(sys.argv[2]))
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=600.0,
                        help="s of the run, from the controller's start, warm-up included")
    parser.add_argument("--warmup", type=float, default=30.0, help="s before measuring")
    parser.add_argument("--rate", type=float, default=1000.0, help="node publish rate, Hz")
    parser.add_argument("--domain-id", type=int,
                        default=int(os.environ.get("ROS_DOMAIN_ID") or 70),
                        help="ROS domain of the node and the controller (ROS_DOMAIN_ID or 70)")
    parser.add_argument("--keep-bag", type=Path, metavar="DIR",
                        help="record to DIR (must not exist) and keep it")
    args = parser.parse_args()
    if not 0 <= args.warmup < args.duration:
        parser.error("--warmup must be at least 0 and less than --duration")
    if args.keep_bag is not None and args.keep_bag.exists():
        parser.error(f"--keep-bag {args.keep_bag} already exists")
    print(f"soak: node {NAMESPACE} realtime {args.rate:g} Hz publish, recording; controller "
          f"{CONTROL_RATE_HZ:g} Hz: {ENGAGE_FORCE_N:g} N for {ENGAGED_S:g} s, 0 N for "
          f"{CYCLE_S - ENGAGED_S:g} s, drive {DRIVE_TORQUE_NM:g} N m; {args.duration:g} s, "
          f"warm-up {args.warmup:g} s, domain {args.domain_id}", flush=True)
    with tempfile.TemporaryDirectory(prefix="clutch_soak_") as work:
        bag = (args.keep_bag.resolve() if args.keep_bag is not None else Path(work) / "bag")
        try:
            run = soak(args, Path(work), bag)
            contents = read_bag(bag)
        except BrokenRun as error:
            print(f"soak: broken run: {error}", flush=True)
            return 1
        missed = report(args, run, contents)
    print(f"soak: {'all targets met' if not missed else f'{missed} target(s) missed'}"
          f"{f'; bag kept in {bag}' if args.keep_bag is not None else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
