#!/usr/bin/env python3
"""Timing study driver: which rclpy timing scheme gives the most regular 1 kHz tick.

Runs ``bench/bare_node.py`` (and ``bench/echo_node.py`` / ``bench/latency_probe.py``) as
subprocesses, one at a time, each with a hard timeout, and collects their JSON reports.  For
every run it also records how busy the rest of the machine was (``other_cores``: CPU cores
used by other processes during the run, from ``/proc/stat`` minus the child's own CPU;
``steal_cores``: time the hypervisor ran something else on our vCPUs; ``cpu_psi``: share of
the run during which some task waited for a CPU, from ``/proc/pressure/cpu``), because the
machine is shared and noisy: runs with ``steal_cores`` above ~0.01 were much worse for every
scheme.

Suites (positional, any order; ``all`` = every suite):

* ``noise``: a pure Python busy loop that counts stalls (gaps between two consecutive
  ``time.monotonic_ns()`` readings), i.e. the floor that no scheme can beat on this machine.
* ``schemes``: every scheme in :data:`SCHEMES` at 1 kHz for ``--duration`` s.
* ``sweep``: the schemes of ``--sweep-schemes`` at each rate of ``--rates`` for
  ``--sweep-duration`` s.
* ``latency``: bare round trip (echo node + probe) and command -> state latency of the bare
  node for the schemes of ``--latency-schemes`` (their tick timing under command traffic is
  reported too).
* ``target``: the recommended scheme (``--target-scheme``) for ``--target-duration`` s,
  checked against the product target (0 overruns, p99 period deviation <= 100 µs).

Every result is appended as one JSON line to ``--out``; a Markdown summary goes to stdout.

Example, from the repository root (the children run with this interpreter and environment)::

    python bench/studies/timing_study.py \
        --domain-id 63 --out /tmp/clutch_timing.jsonl noise schemes sweep latency target
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Self

# The helpers stay in bench/, where bench/node_realtime.py runs them too.
BENCH = Path(__file__).resolve().parents[1]
PYTHON = sys.executable

#: Prepended to every scheme's arguments (later options win), so that a scheme only states
#: what it changes and does not inherit bare_node.py's defaults (the recommended scheme).
NEUTRAL = ["--fifo-prio", "0", "--no-drain-at-tick", "--timerslack-ns", "1", "--gc", "freeze"]
#: Tuned defaults shared by the hand-written loops: timer slack 1 ns, gc frozen after setup.
TUNED = ["--timerslack-ns", "1", "--gc", "freeze"]
#: rclpy as usually written: kernel timer slack (50 µs), default gc.
STOCK = ["--timerslack-ns", "0", "--gc", "default"]

#: name -> (description, bare_node.py arguments).  Rate/duration are added per run.
SCHEMES: dict[str, tuple[str, list[str]]] = {
    "hybrid-g300-b100-fifo": (
        ("hybrid: EventsExecutor spin_once until 300 us before, time.sleep until 100 us "
         "before, busy-wait, take pending commands at the tick, SCHED_FIFO 50"),
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "100",
         "--drain-at-tick", "--fifo-prio", "50"]),
    "loop-events-b300-drain-fifo": (
        ("RECOMMENDED (= bare_node.py defaults): spin_once until 300 us before, busy-wait "
         "the last 300 us, take pending commands at the tick, SCHED_FIFO 50"),
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "300",
         "--drain-at-tick", "--fifo-prio", "50"]),
    "hybrid-g300-b100": (
        "the recommended hybrid without SCHED_FIFO (no CAP_SYS_NICE)",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "100",
         "--drain-at-tick"]),
    "timer-single-stock": (
        "(a) create_timer(STEADY) + SingleThreadedExecutor.spin(), stock process",
        ["--scheme", "timer", "--executor", "single", *STOCK]),
    "timer-single": (
        "(a) create_timer(STEADY) + SingleThreadedExecutor.spin(), slack 1 ns + gc.freeze",
        ["--scheme", "timer", "--executor", "single", *TUNED]),
    "timer-events-stock": (
        "(b) create_timer(STEADY) + EventsExecutor spin_once(0.1) loop, stock process",
        ["--scheme", "timer", "--executor", "events", *STOCK]),
    "timer-events": (
        "(b) create_timer(STEADY) + EventsExecutor spin_once(0.1) loop, slack 1 ns + gc.freeze",
        ["--scheme", "timer", "--executor", "events", *TUNED]),
    "loop-events-g0": (
        "(c) hand loop, EventsExecutor spin_once(remaining) up to the deadline",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "0", "--busy-us", "0",
         *TUNED]),
    "loop-events-g200-sleep": (
        "(c) hand loop, spin_once until 200 us before, time.sleep to the deadline",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "200", "--busy-us", "0",
         *TUNED]),
    "loop-events-b50": (
        "(d) hand loop, spin_once until 50 us before, busy-wait the last 50 us",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "50", "--busy-us", "50",
         *TUNED]),
    "loop-events-b100": (
        "(d) hand loop, spin_once until 100 us before, busy-wait the last 100 us",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "100", "--busy-us", "100",
         *TUNED]),
    "loop-events-b200": (
        "(d) hand loop, spin_once until 200 us before, busy-wait the last 200 us",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "200", "--busy-us", "200",
         *TUNED]),
    "loop-events-b300": (
        "(d) hand loop, spin_once until 300 us before, busy-wait the last 300 us",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "300",
         *TUNED]),
    "loop-events-b100-stockslack": (
        "(d) b100 with the kernel's 50 us timer slack (ablation)",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "100", "--busy-us", "100",
         "--timerslack-ns", "0", "--gc", "freeze"]),
    "loop-events-b100-gcdefault": (
        "(d) b100 with the default garbage collector (ablation)",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "100", "--busy-us", "100",
         "--timerslack-ns", "1", "--gc", "default"]),
    "loop-events-b100-fifo": (
        "(d) b100 with the tick thread in SCHED_FIFO 50 (needs root/CAP_SYS_NICE)",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "100", "--busy-us", "100",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-b50-fifo": (
        "(d) b50 with the tick thread in SCHED_FIFO 50",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "50", "--busy-us", "50",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-b200-fifo": (
        "(d) b200 with the tick thread in SCHED_FIFO 50",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "200", "--busy-us", "200",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-b150-fifo": (
        "(d) b150 with the tick thread in SCHED_FIFO 50",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "150", "--busy-us", "150",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-b300-fifo": (
        "(d) b300 with the tick thread in SCHED_FIFO 50",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "300",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-g300-b100-fifo": (
        "hybrid: spin_once until 300 us before, sleep until 100 us before, busy-wait, FIFO",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "300", "--busy-us", "100",
         "--fifo-prio", "50", *TUNED]),
    "loop-events-g400-b150-fifo": (
        "hybrid: spin_once until 400 us before, sleep until 150 us before, busy-wait, FIFO",
        ["--scheme", "loop", "--executor", "events", "--guard-us", "400", "--busy-us", "150",
         "--fifo-prio", "50", *TUNED]),
    "loop-single-b100": (
        "(d) b100 hand loop with SingleThreadedExecutor.spin_once",
        ["--scheme", "loop", "--executor", "single", "--guard-us", "100", "--busy-us", "100",
         *TUNED]),
    "poll-b100": (
        "executor-free: sleep + 100 us busy-wait, take_message() at each tick",
        ["--scheme", "poll", "--executor", "events", "--busy-us", "100", *TUNED]),
    "poll-b100-fifo": (
        "executor-free poll-b100 with the tick thread in SCHED_FIFO 50",
        ["--scheme", "poll", "--executor", "events", "--busy-us", "100", "--fifo-prio", "50",
         *TUNED]),
    "poll-b150-fifo": (
        "executor-free, sleep + 150 us busy-wait, SCHED_FIFO 50",
        ["--scheme", "poll", "--executor", "events", "--busy-us", "150", "--fifo-prio", "50",
         *TUNED]),
    "poll-b200-fifo": (
        "executor-free, sleep + 200 us busy-wait, SCHED_FIFO 50",
        ["--scheme", "poll", "--executor", "events", "--busy-us", "200", "--fifo-prio", "50",
         *TUNED]),
}


# --------------------------------------------------------------------------- machine load
def _proc_stat_jiffies() -> tuple[int, int]:
    """Return (busy, steal) jiffies summed over all CPUs from /proc/stat."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = fields[:8]
    return user + nice + system + irq + softirq, steal


def _psi_some_us() -> int | None:
    """Return the cumulative 'some' CPU pressure stall time in µs, or None."""
    try:
        with open("/proc/pressure/cpu") as f:
            for line in f:
                if line.startswith("some"):
                    return int(line.split("total=")[1])
    except (OSError, IndexError, ValueError):
        pass
    return None


class LoadMeter:
    """Measures machine load caused by *other* processes around one child-process run."""

    def __enter__(self) -> Self:
        """Take the start snapshot."""
        self.t0 = time.monotonic()
        self.busy0, self.steal0 = _proc_stat_jiffies()
        self.psi0 = _psi_some_us()
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.child0 = ru.ru_utime + ru.ru_stime
        self.self0 = time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        """Take the end snapshot and compute :attr:`result`."""
        wall = time.monotonic() - self.t0
        busy1, steal1 = _proc_stat_jiffies()
        hz = os.sysconf("SC_CLK_TCK")
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        own = (ru.ru_utime + ru.ru_stime - self.child0) + (time.process_time() - self.self0)
        psi1 = _psi_some_us()
        self.result = {
            "run_wall_s": wall,
            "other_cores": max(0.0, ((busy1 - self.busy0) / hz - own) / wall),
            "steal_cores": (steal1 - self.steal0) / hz / wall,
            "cpu_psi": (psi1 - self.psi0) / 1e6 / wall if psi1 is not None else None,
            "loadavg_1min_end": os.getloadavg()[0],
        }


# --------------------------------------------------------------------------- processes
def child_env(domain_id: int) -> dict:
    """Environment for the child processes (ROS domain, no .pyc files next to the scripts)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("AMENT_PREFIX_PATH", str(Path(PYTHON).resolve().parents[1]))
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _last_json(text: str) -> dict | None:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                return None
    return None


def _stop(proc: subprocess.Popen, grace_s: float = 5.0) -> tuple[str, str]:
    """SIGINT ``proc``, then SIGKILL after ``grace_s`` seconds; return its (stdout, stderr)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


def run_bare(args: argparse.Namespace, extra: list[str], rate: float, duration: float) -> dict:
    """Run one bare_node.py measurement and return its report plus machine-load data."""
    cmd = [PYTHON, str(BENCH / "bare_node.py"), "--rate", str(rate),
           "--duration", str(duration), "--warmup", str(args.warmup), *NEUTRAL, *extra]
    with LoadMeter() as meter:
        try:
            proc = subprocess.run(cmd, env=child_env(args.domain_id), capture_output=True,
                                  check=False, text=True, timeout=duration + args.warmup + 30)
            report = _last_json(proc.stdout) or {"error": proc.stderr[-2000:]}
        except subprocess.TimeoutExpired as exc:
            report = {"error": f"timeout after {exc.timeout} s"}
    report.update(meter.result)
    report["cmd"] = " ".join(cmd)
    return report


def run_rtt(args: argparse.Namespace, executor: str) -> dict:
    """Bare ping -> pong round trip with echo_node.py (``executor``) and latency_probe.py."""
    env = child_env(args.domain_id)
    echo = subprocess.Popen(
        [PYTHON, str(BENCH / "echo_node.py"), "--executor", executor,
         "--duration", str(args.latency_timeout)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with LoadMeter() as meter:
            report = _probe(args, ["--mode", "rtt"], env)
        report.update(meter.result)
    finally:
        _stop(echo)
    report["echo_executor"] = executor
    return report


def run_cmd_latency(args: argparse.Namespace, scheme: str) -> dict:
    """Command -> state latency of bare_node.py running ``scheme`` at 1 kHz in /bench."""
    env = child_env(args.domain_id)
    bare_cmd = [PYTHON, str(BENCH / "bare_node.py"), "--namespace", "/bench", "--rate", "1000",
                "--duration", "0", "--warmup", "1", *NEUTRAL, *SCHEMES[scheme][1]]
    bare = subprocess.Popen(bare_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        with LoadMeter() as meter:
            probe = _probe(args, ["--mode", "cmd", "--namespace", "/bench"], env)
        probe.update(meter.result)
    finally:
        out, err = _stop(bare)
    timing = _last_json(out) or {"error": err[-2000:]}
    return {"scheme": scheme, "probe": probe, "bare": timing}


def _probe(args: argparse.Namespace, mode_args: list[str], env: dict) -> dict:
    cmd = [PYTHON, str(BENCH / "latency_probe.py"), *mode_args,
           "--samples", str(args.latency_samples)]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False,
                              timeout=args.latency_timeout)
        return _last_json(proc.stdout) or {"error": proc.stderr[-2000:]}
    except subprocess.TimeoutExpired as exc:
        return {"error": f"timeout after {exc.timeout} s"}


def measure_noise(seconds: float, fifo: bool = False) -> dict:
    """Busy-loop for ``seconds`` [s] and count stalls between consecutive clock readings.

    With ``fifo`` the loop runs in SCHED_FIFO 50 in chunks of 0.5 s separated by 0.1 s pauses
    (so that the kernel's RT throttling, 95 % of each second, never kicks in): the stalls
    left are those caused by the hypervisor and interrupts, not by other processes.

    :return: stall counts per size bucket (µs, a stall is a gap of more than 20 µs), the
        largest stall (µs), and the stalled share of the busy time.
    """
    clock = time.monotonic_ns
    buckets = [20, 50, 100, 200, 500, 1000, 5000]
    counts = [0] * len(buckets)
    stalled = 0
    largest = 0
    busy_ns = 0
    chunk_ns = int(0.5e9) if fifo else int(seconds * 1e9)
    fifo_ok = False
    with LoadMeter() as meter:
        if fifo:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
                fifo_ok = True
            except (OSError, AttributeError):
                pass
        try:
            while busy_ns < seconds * 1e9:
                t_start = last = clock()
                t_end = t_start + min(chunk_ns, int(seconds * 1e9) - busy_ns)
                while last < t_end:
                    now = clock()
                    gap = now - last
                    if gap > 20_000:
                        stalled += gap
                        largest = max(largest, gap)
                        for i in range(len(buckets) - 1, -1, -1):
                            if gap >= buckets[i] * 1000:
                                counts[i] += 1
                                break
                    last = now
                busy_ns += last - t_start
                if fifo:
                    time.sleep(0.1)
        finally:
            if fifo_ok:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    result = {
        "fifo": fifo_ok,
        "seconds": seconds,
        "stalls_by_min_us": dict(zip(map(str, buckets), counts, strict=True)),
        "stalls_over_100us_per_s": sum(counts[2:]) / seconds,
        "stalls_over_1ms": sum(counts[5:]),
        "largest_stall_us": largest / 1e3,
        "stalled_share": stalled / busy_ns,
    }
    result.update(meter.result)
    return result


# --------------------------------------------------------------------------- output
def _fmt(value, digits: int = 0) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


TABLE_HEADER = (
    "| scheme | rate Hz | ticks | overruns | dev p50 µs | dev p99 µs | dev p99.9 µs | "
    "dev max µs | late p99 µs | work p50 µs | CPU (1 core) | other cores | steal cores | "
    "cpu psi |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def table_row(name: str, r: dict) -> str:
    """One Markdown table row for a bare_node.py report."""
    if "error" in r:
        return f"| {name} | {_fmt(r.get('rate_hz'))} | error: {r['error'][:80]} |"
    late = r.get("lateness", {})
    work = r.get("work", {})
    return (
        f"| {name} | {_fmt(r['rate_hz'])} | {r['ticks']} | {r['overruns']} | "
        f"{_fmt(r['dev_p50_us'], 1)} | {_fmt(r['dev_p99_us'], 1)} | "
        f"{_fmt(r['dev_p999_us'], 0)} | {_fmt(r['dev_max_us'], 0)} | "
        f"{_fmt(late.get('p99_us'), 1)} | {_fmt(work.get('p50_us'), 0)} | "
        f"{_fmt(r['cpu_fraction'], 3)} | {_fmt(r.get('other_cores'), 2)} | "
        f"{_fmt(r.get('steal_cores'), 3)} | {_fmt(r.get('cpu_psi'), 2)} |"
    )


class Recorder:
    """Appends results to the JSON-lines file and echoes progress to stderr."""

    def __init__(self, path: str) -> None:
        """Open ``path`` for appending (created if missing)."""
        self.path = path

    def add(self, suite: str, name: str, result: dict) -> dict:
        """Store one result tagged with its suite and name; return it."""
        result = {"suite": suite, "name": name, "time": time.time(), **result}
        with open(self.path, "a") as f:
            f.write(json.dumps(result) + "\n")
        return result


def log(msg: str) -> None:
    """Progress message on stderr."""
    sys.stderr.write(f"[{time.strftime('%H:%M:%S')}] {msg}\n")
    sys.stderr.flush()


# --------------------------------------------------------------------------- suites
def suite_noise(args, rec: Recorder) -> None:
    """Run the busy-loop stall counter, in normal scheduling and in SCHED_FIFO."""
    print("\n### Machine noise (pure Python busy loop, no ROS)\n")
    print("| policy | seconds | stalls >100 µs per s | stalls >1 ms | largest µs | "
          "stalled share | buckets (min µs: count) | other cores |")
    print("|---|---|---|---|---|---|---|---|")
    for fifo in (False, True):
        label = "SCHED_FIFO" if fifo else "SCHED_OTHER"
        log(f"noise: busy loop {label} for {args.noise_duration} s")
        r = rec.add("noise", label, measure_noise(args.noise_duration, fifo))
        if fifo and not r["fifo"]:
            label += " (refused)"
        print(f"| {label} | {r['seconds']:g} | {r['stalls_over_100us_per_s']:.0f} | "
              f"{r['stalls_over_1ms']} | {r['largest_stall_us']:.0f} | "
              f"{r['stalled_share']:.2%} | {r['stalls_by_min_us']} | {r['other_cores']:.2f} |")


def suite_schemes(args, rec: Recorder) -> None:
    """All (selected) schemes at 1 kHz; rounds are interleaved to spread the noise."""
    names = args.schemes or list(SCHEMES)
    rows = []
    for rnd in range(args.repeat):
        for name in names:
            log(f"schemes: round {rnd + 1}/{args.repeat} {name} 1000 Hz {args.duration} s")
            r = rec.add("schemes", name, run_bare(args, SCHEMES[name][1], 1000.0, args.duration))
            rows.append(table_row(name, r))
    print(f"\n### Schemes at 1 kHz, {args.duration:g} s each\n")
    print(TABLE_HEADER)
    print("\n".join(rows))
    print()
    for name in names:
        print(f"- `{name}`: {SCHEMES[name][0]}")


def suite_sweep(args, rec: Recorder) -> None:
    """Rate sweep for the selected schemes."""
    rows = []
    for name in args.sweep_schemes:
        for rate in args.rates:
            log(f"sweep: {name} {rate:g} Hz {args.sweep_duration} s")
            r = rec.add("sweep", name, run_bare(args, SCHEMES[name][1], rate,
                                                args.sweep_duration))
            rows.append(table_row(name, r))
    print(f"\n### Rate sweep, {args.sweep_duration:g} s per rate\n")
    print(TABLE_HEADER)
    print("\n".join(rows))


def suite_latency(args, rec: Recorder) -> None:
    """Round-trip and command -> state latency baselines."""
    print("\n### Latency baselines (probe-side steady clock)\n")
    print("| measurement | samples | lost | median µs | p90 µs | p99 µs | max µs | "
          "node dev p99 µs | node overruns | node CPU | other cores |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for executor in ("events", "single"):
        log(f"latency: rtt with echo executor {executor}")
        r = rec.add("latency", f"rtt-echo-{executor}", run_rtt(args, executor))
        print(_latency_row(f"ping->pong, echo {executor}", r, {}))
    for scheme in args.latency_schemes:
        log(f"latency: cmd -> state with {scheme}")
        r = rec.add("latency", f"cmd-{scheme}", run_cmd_latency(args, scheme))
        print(_latency_row(f"normal_force->applied, {scheme}", r["probe"], r["bare"]))


def _latency_row(label: str, probe: dict, bare: dict) -> str:
    if "error" in probe:
        return f"| {label} | error: {probe['error'][:80]} |"
    lat = probe["latency"]
    return (
        f"| {label} | {probe['samples']} | {probe['lost']} | {_fmt(lat.get('p50_us'))} | "
        f"{_fmt(lat.get('p90_us'))} | {_fmt(lat.get('p99_us'))} | {_fmt(lat.get('max_us'))} | "
        f"{_fmt(bare.get('dev_p99_us'), 1)} | {_fmt(bare.get('overruns'))} | "
        f"{_fmt(bare.get('cpu_fraction'), 3)} | {_fmt(probe.get('other_cores'), 2)} |"
    )


def suite_target(args, rec: Recorder) -> None:
    """Long run of the recommended scheme, checked against the product target."""
    name = args.target_scheme
    rows = []
    for rnd in range(args.target_repeat):
        log(f"target: {name} 1000 Hz {args.target_duration} s ({rnd + 1}/{args.target_repeat})")
        r = rec.add("target", name, run_bare(args, SCHEMES[name][1], 1000.0,
                                             args.target_duration))
        ok = "error" not in r and r["overruns"] == 0 and r["dev_p99_us"] <= 100.0
        rows.append(table_row(name, r) + f" {'PASS' if ok else 'FAIL'}")
    print(f"\n### Target check: {name}, 1 kHz, {args.target_duration:g} s "
          "(0 overruns, p99 dev <= 100 µs)\n")
    print(TABLE_HEADER + "---|")
    print("\n".join(rows))


SUITES = {
    "noise": suite_noise,
    "schemes": suite_schemes,
    "sweep": suite_sweep,
    "latency": suite_latency,
    "target": suite_target,
}


def main(argv=None) -> int:
    """Parse the command line and run the requested suites."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("suites", nargs="+", choices=[*SUITES, "all"])
    p.add_argument("--domain-id", type=int, default=63, help="ROS_DOMAIN_ID of the children")
    p.add_argument("--out", default="/tmp/clutch_timing_study.jsonl",
                   help="JSON-lines result file (appended)")
    p.add_argument("--duration", type=float, default=20.0, help="schemes: seconds per run")
    p.add_argument("--warmup", type=float, default=1.0, help="unmeasured warm-up per run [s]")
    p.add_argument("--repeat", type=int, default=1, help="schemes: rounds")
    p.add_argument("--schemes", nargs="+", choices=list(SCHEMES), metavar="NAME",
                   help="schemes: subset of SCHEMES (put the suites before this option)")
    p.add_argument("--rates", type=float, nargs="+", default=[1000, 2000, 3000, 5000, 8000])
    p.add_argument("--sweep-duration", type=float, default=10.0)
    p.add_argument("--sweep-schemes", nargs="+", choices=list(SCHEMES), metavar="NAME",
                   default=["loop-events-b300-drain-fifo", "hybrid-g300-b100-fifo",
                            "poll-b100-fifo", "timer-single", "timer-events"])
    p.add_argument("--latency-samples", type=int, default=2000)
    p.add_argument("--latency-timeout", type=float, default=120.0,
                   help="hard timeout of each latency probe run [s]")
    p.add_argument("--latency-schemes", nargs="+", choices=list(SCHEMES), metavar="NAME",
                   default=["loop-events-b300-drain-fifo", "hybrid-g300-b100-fifo",
                            "poll-b100-fifo", "timer-single", "timer-events"])
    p.add_argument("--noise-duration", type=float, default=20.0)
    p.add_argument("--target-scheme", choices=list(SCHEMES), metavar="NAME",
                   default="loop-events-b300-drain-fifo")
    p.add_argument("--target-duration", type=float, default=60.0)
    p.add_argument("--target-repeat", type=int, default=1)
    args = p.parse_args(argv)
    suites = list(SUITES) if "all" in args.suites else args.suites
    rec = Recorder(args.out)
    log(f"results -> {args.out}; ROS_DOMAIN_ID={args.domain_id}")
    for suite in suites:
        SUITES[suite](args, rec)
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
