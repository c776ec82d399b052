"""Every live benchmark in bench/ runs for about a second and prints its report, so a script
broken by a change fails here instead of the next time someone measures. The frozen studies
in bench/studies/ are not run. The scripts run one after another in one test (each would
load the machine for the parallel test workers) and in normal scheduling, never SCHED_FIFO,
so they cannot starve those workers."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from support import ROOT, child_env, unique_domain_id, worker_domain_ids

pytestmark = pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark

# Scripts that give their runs the consecutive domain ids from --domain-id on: how many.
CONSECUTIVE_DOMAIN_IDS = {"node_realtime.py": 6, "busy_wait.py": 3, "recording_cost.py": 3}

# (script in bench/ and its options for a short run; regular expressions its output must
# match, one line each; hard timeout in s). The test's own timeout is their sum.
# node_realtime.py also runs bare_node.py, stall_probe.py, echo_node.py and latency_probe.py
# (the echo round trip line comes from the last two); bare_node.py and stall_probe.py run on
# their own as well, with their default options.
RUNS = [
    (["model_steps.py", "--seconds", "0.05", "--repeats", "1"],
     [r"^fixed +[\d,]+ +1\.00$",
      r"^fixed friction (meets|MISSES) the 100,000 steps/s target$"], 10),
    # At least one whole 3-block cycle of the 4-shaft case, in which every clutch locks and
    # unlocks once.
    (["driveline_steps.py", "--seconds", "0.05", "--repeats", "1"],
     [r"^single clutch \(ClutchPlant\) +[\d,]+ +1\.00$",
      r"^4 shafts, 3 clutches, locking and unlocking +[\d,]+ +[\d.]+$",
      r"^4-shaft case: [1-9]\d* locks and [1-9]\d* unlocks \(locks/unlocks: "
      r"c1 [1-9]\d*/[1-9]\d*, c2 [1-9]\d*/[1-9]\d*, c3 [1-9]\d*/[1-9]\d*\) in \d+ blocks of "
      r"1000 steps over 1 repeat\(s\)$",
      r"^two-shaft fast path (keeps its loss within|LOSES more than) 10 % vs the single "
      r"clutch: ratio [\d.]+ ",
      r"^4 shafts, 3 clutches (meets|MISSES) the 50,000 steps/s target: [\d,]+ steps/s here, "
      r"ratio [\d.]+ to the single clutch; projection \(not a measurement\): [\d,]+ steps/s"],
     15),
    # The script itself fails unless no case locked and the actuators stayed in contact.
    (["actuator_steps.py", "--seconds", "0.05", "--repeats", "1"],
     [r"^held command: ideal +[\d,]+ +[\d,]+ +[\d,]+ +1\.00 +1\.00$",
      r"^varying command: hydraulic +[\d,]+ +[\d,]+ +[\d,]+ +[\d.]+ +[\d.]+$",
      r"^  varying command: electromechanical: [\d,]+ steps, normal force [\d.]+ to [\d.]+ N, "
      r"\|slip\| [\d.]+ to [\d.]+ rad/s$",
      r"^no case locked; the actuators were in contact throughout$",
      r"^held command: the hydraulic actuator settled exactly by the end: (yes|no)",
      r"^hydraulic, varying command, (meets|MISSES) the 0\.6 x ideal target: ratio [\d.]+$",
      r"^electromechanical, varying command, (meets|MISSES) the 0\.6 x ideal target: ratio "
      r"[\d.]+$"], 30),
    (["steps_vs_commit.py", "--baseline", "HEAD", "--rounds", "1", "--seconds", "0.05"],
     [r"^baseline +[\d,]+ +[\d,]+ +[\d,]+$", r"^this tree +[\d,]+ +[\d,]+ +[\d,]+$",
      r"^this tree (keeps|LOSES) the single clutch's speed within 10 % of HEAD: ratio of "
      r"medians [\d.]+$"], 20),
    (["steps_vs_commit.py", "--baseline", "HEAD", "--case", "four-shafts", "--rounds", "1",
      "--seconds", "0.05"],
     [r"^baseline +[\d,]+ +[\d,]+ +[\d,]+$", r"^this tree +[\d,]+ +[\d,]+ +[\d,]+$",
      r"^this tree (keeps|LOSES) the four-shaft case's speed within 5 % of HEAD: ratio of "
      r"medians [\d.]+$"], 20),
    (["steps_vs_commit.py", "--baseline", "HEAD", "--case", "transmission", "--rounds", "1",
      "--seconds", "0.05"],
     [r"^this tree, transmission +[\d,]+ +[\d,]+ +[\d,]+$",
      r"^this tree (keeps|LOSES) the four-shaft case's speed within 5 % of HEAD",
      r"^the transmission case (meets|MISSES) 0.5 x the four-shaft case's steps/s in this "
      r"tree: ratio of medians [\d.]+$"], 25),
    (["simulate_record.py", "--repeats", "1"],
     [r"^simulate --record +median wall +[\d.]+ ms = +[\d.]+ x real time",
      r"^whole command with start-up: [\d.]+ s$",
      r"^simulate --record (meets|MISSES) the 20 x real time target$"], 10),
    (["bag_write.py", "--messages", "2000", "--repeats", "1"],
     [r"^ +12-byte payload: write +[\d.]+ us/message \((meets|MISSES)\), write_batch of 14 +"
      r"[\d.]+ us/message \((meets|MISSES)\), longest batch +[\d.]+ us$"], 10),
    # Both cases, each with all four nodes; the impaired ones as their parameters say.
    (["node_tick.py", "--ticks", "1000"],
     [r"^node tick, publish 1000 Hz, step 10000 Hz, 1000 ticks each in blocks of 1000:$",
      r"^node tick at 10000 Hz \(publish = step\), 1000 ticks each in blocks of 1000:$",
      r"^  impaired nodes: base_speed_sensor, follower_speed_sensor, torque_estimate \(delays "
      r"in periods 0, 0, 5\); publish_truth: impaired no, impaired\+truth yes$",
      r"^  impaired\+truth: median +[\d.]+ us, p99 +[\d.]+ us, longest +[\d.]+ us$",
      r"^  recording / plain: [\d.]+ \(median of per-block ratios\), [\d.]+ \(ratio of "
      r"medians\); [+-][\d.]+ us per tick \(median of per-block differences\)$",
      r"^  impaired\+truth / impaired: [\d.]+ \(median of per-block ratios\)",
      r"^three state impairments, truth not published, (meets|MISSES) the <= 10% target at "
      r"publish 1000 Hz, step 10000 Hz: ratio [\d.]+ \(median of per-block ratios\), "
      r"[+-][\d.]+ us per tick$",
      r"^impairments\.publish_truth adds [+-][\d.]+ us per tick at publish 1000 Hz, step "
      r"10000 Hz: ratio [\d.]+ to impaired, [\d.]+ to plain$"], 20),
    (["bare_node.py", "--duration", "1", "--warmup", "0.2", "--fifo-prio", "0"],
     [r'^\{.*"fifo": false, .*"ticks": [1-9]\d*, .*\}$'], 10),
    (["stall_probe.py", "--duration", "1", "--warmup", "0.2", "--fifo-prio", "0"],
     [r'^\{"ticks": [1-9]\d*, .*"period_deviation_p99_us": \d+, .*\}$'], 10),
    # A warm-up of 3 s leaves the product node time to start before it is stopped (its
    # imports alone take 1.5 s on a loaded VM).
    (["node_realtime.py", "--duration", "1", "--warmup", "3", "--record", "--fifo-prio", "0",
      "--latency-samples", "20", "--sweep", "1000", "--sweep-duration", "0.5", "--trials", "1"],
     [r"^  node +overruns +\d+ in +\d+ late ticks +period deviation p99 +[\d.]+ us +CPU +"
      r"[\d.]+ % of a core +command latency p50 +[\d.]+ us",
      r"^  echo round trip p50 [\d.]+ us, p99 [\d.]+ us$",
      r"^  verdict: overruns (ok|MISS), p99 (ok|MISS), CPU (ok|MISS), latency (ok|MISS)$",
      r"^  highest rate losing at most 1 % of periods more than the probe: bare \d+ Hz, node "
      r"\d+ Hz = +\d+ %"], 60),
    (["driveline_node.py", "--duration", "1", "--rounds", "1"],
     [r"^  round 1: probe \d+ lost in \d+ ticks \([\d.]+ %\), CPU \d+ %; node \d+ lost in "
      r"\d+ ticks",
      r"^median periods lost: node [\d.]+ %, probe [\d.]+ %, node - probe [+-][\d.]+ % "
      r"\(target <= 1 %\): (meets|MISSES)$"], 30),
    (["busy_wait.py", "--duration", "1", "--warmup", "0.5", "--rounds", "1", "--busy-us", "0"],
     [r"^bare obvious \(timer\) +[\d.]+ +1\.00 ",
      r"^node sim\.busy_wait 0 us +[\d.]+ +[\d.]+ +[\d.]+ +[\d.]+ +[\d.]+ +\d+ +\d+ +\d+$",
      r"^node sim\.busy_wait 0 us (meets|MISSES) the 1\.3 x CPU target$"], 40),
    (["recording_cost.py", "--duration", "1", "--warmup", "3", "--rounds", "1", "--fifo-prio",
      "0"],
     [r"^  round 1: probe \d+ in \d+, plain \d+ in \d+, recording \d+ in \d+ \(\d+ right "
      r"after a chunk finish",
      r"^recording (meets|MISSES) the target: [+-]?[\d.]+ periods"], 45),
    # fixture_steps.py leases its own domain ids (msg_adapters.testing); about 20 s: it
    # starts five nodes, and for each closed loop two processes (triggered_controller.py with
    # a triggered node, or with echo_node.py, plain or --states).
    (["fixture_steps.py", "--rounds", "1", "--calls", "20", "--newcomer-calls", "10", "--many",
      "1000", "--many-calls", "1", "--every", "20", "--window", "0.3", "--warmup", "0.2"],
     [r"^\(a\) floor: wait set, every state topic +[\d,]+ +[\d,]+ +[\d,]+ +1\.00  floor_all$",
      r"^\(b\) fixture step\(\) vs the floor of every state topic: [\d.]+ \(target >= 0\.80\): "
      r"(PASS|MISS); vs joint_states only: [\d.]+$",
      r"^\(c\) step\(1000\), last state only, sim\.step_rate 1000: [\d,]+ periods/s \(target "
      r">= 20,000\): (PASS|MISS); the plant alone does [\d,]+: [\d.]+ of it$",
      r"^\(c\) every state published: [\d,]+ periods/s, [\d.]+ x slower than the last state "
      r"only$",
      r"^\(d\) floor: a period's state messages echoed, observer on every topic +[\d,]+ +[\d,]+ "
      r"+[\d,]+ +1\.00  echo_observed$",
      r"^\(d\) triggered loop, through the fixture, vs its floor: [\d.]+ \(target >= 0\.80\): "
      r"(PASS|MISS); vs one Float64 back and forth: [\d.]+$",
      r"^\(d\) triggered loop, nobody observing, vs its floor: [\d.]+ \(target >= 0\.80\): "
      r"(PASS|MISS); vs one Float64 back and forth: [\d.]+$"], 90),
    # review_bag.py makes a 1 s bag and reads it back every way it compares; replay on
    # ROS_DOMAIN_ID. About 25 s.
    (["review_bag.py", "--durations", "1", "--repeats", "1", "--replay"],
     [r"^single_1s: [\d,]+ messages, \d+ MB; median of 1",
      r"^rosbags: iterate and deserialize +[\d.]+ +\d+$",
      r"^review --plot +[\d.]+ +\d+$",
      r"^replay \(as fast as it goes\) +[\d.]+ +\d+$",
      r"^rosbags / review: [\d.]+ x \(target >= 5\); resimulate / simulate --record: [\d.]+ x "
      r"\(target <= 1\.5\)$"], 90),
    # sweep_throughput.py: two tiny sweeps and their runs as simulate processes; about 3 s.
    (["sweep_throughput.py", "--runs", "2", "--cost-runs", "4", "--rounds", "1"],
     [r"^sweep --workers 2, 2 runs, open loop +[\d.]+ +[\d.]+ +[\d.]+$",
      r"^simulate, 2 at a time, 2 runs, open loop +[\d.]+ +[\d.]+ +[\d.]+$",
      r"^open loop: sweep / simulate runs/s [\d.]+ \(ratio of medians, target >= 0\.9\): "
      r"(meets|MISSES)$",
      r"^  open loop, 4 runs: the sweep's own cost [\d.]+ % of its CPU time .*: "
      r"(meets|MISSES)$",
      r"^  open loop: own cost fitted to both: -?[\d.]+ s at start-up \+ -?[\d.]+ ms a run"],
     30),
    # soak.py takes its domain id from ROS_DOMAIN_ID; about 5 s (node, controller, bag read).
    (["soak.py", "--duration", "3", "--warmup", "1"],
     [r"^memory \(VmRSS, every 1 s\): [\d.]+ MB at the end of the warm-up \(1 s\), [\d.]+ MB at "
      r"the end \(3 s\), max [\d.]+ MB",
      r"^  memory growth after the warm-up [+-][\d.]+ MB \(target <= 5 MB\): (meets|MISSES)$",
      r"^CPU after the warm-up: [\d.]+ % of a core$",
      r"^loop: [1-9]\d* ticks, overruns \d+ in \d+ late ticks",
      r"^  stops cleanly: exit code -?\d+ [\d.]+ s after SIGINT \(target 0 within 5 s\): "
      r"(meets|MISSES)$",
      r"^  every tick in the bag: \d+ /soak/joint_states messages, ticks \+ 1 = \d+ .*: "
      r"(meets|MISSES)$",
      r"^  stamps strictly increase.* periods \(ticks \+ overruns - behind \d+\): (meets|MISSES)$",
      r"^  bag reads back: \d+ of \d+ messages deserialise; metadata\.yaml lists \d+.*: "
      r"(meets|MISSES)$"], 15),
]


def consecutive_domain_ids(count: int) -> list[int]:
    """`count` consecutive ids, all handed out by unique_domain_id() to this worker, so no
    other test uses them meanwhile (drawn on where the worker's range wraps around)."""
    ids = [unique_domain_id() for _ in range(count)]
    for _ in worker_domain_ids():  # once round the range: ids in use may leave no run
        if ids[-1] - ids[0] == count - 1:
            return ids
        ids = [*ids[1:], unique_domain_id()]
    raise RuntimeError(f"no {count} consecutive free ROS domain ids in this worker's range")


def run_script(command: list[str], domain_id: int, timeout_s: float) -> tuple[str, str]:
    """Run a bench script to its end; returns (error or "", its output). The script gets its
    own process group, so a timeout also kills the processes it started."""
    process = subprocess.Popen([sys.executable, str(ROOT / "bench" / command[0]), *command[1:]],
                               cwd=ROOT, env=child_env(domain_id), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        stdout, stderr = process.communicate()
        return f"no exit within {timeout_s:g} s", stdout + stderr
    if process.returncode != 0:
        return f"exit code {process.returncode}", stdout + stderr
    return "", stdout


@pytest.mark.timeout(sum(timeout_s for _, _, timeout_s in RUNS) + 30)
def test_every_live_benchmark_runs_and_reports():
    failures, seconds = [], []
    for command, patterns, timeout_s in RUNS:
        script = command[0]
        if script in CONSECUTIVE_DOMAIN_IDS:
            domain_id = consecutive_domain_ids(CONSECUTIVE_DOMAIN_IDS[script])[0]
            command = [*command, "--domain-id", str(domain_id)]
        else:
            domain_id = unique_domain_id()
        start_s = time.monotonic()
        error, output = run_script(command, domain_id, timeout_s)
        seconds.append(f"{script} {time.monotonic() - start_s:.1f} s")
        missing = [pattern for pattern in patterns
                   if not re.search(pattern, output, re.MULTILINE)]
        if error or missing:
            reason = error or "no line matches " + ", ".join(repr(p) for p in missing)
            failures.append(f"{' '.join(command)}: {reason}\n{output[-3000:]}")
    print("; ".join(seconds))  # shown with -s, or beside a failure
    assert not failures, "\n\n".join(failures)
