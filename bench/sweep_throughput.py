"""A sweep's throughput against the same runs as plain `clutch-sim simulate` processes, and
the sweep's own cost, side by side in one run.

Run: python bench/sweep_throughput.py [--runs 16] [--cost-runs 320] [--rounds 5] [--workers 2]
         [--closed-loop]
Each round measures, in alternating order:
- sweep: `clutch-sim sweep SPEC --out DIR --workers N` over `--runs` runs of the 1 s
  engagement scenario, friction.kinetic_coefficient uniform in [0.25, 0.35]; the command
  runs in a child of this script through the CLI's main(), which reports its own CPU time
  (RUSAGE_SELF: the parent's) and its reaped workers' (RUSAGE_CHILDREN), and whose run_one is
  wrapped to time each run in its worker with time.process_time;
- simulate: the same runs' parameter sets (clutch_sim.sweep.sampling.run_values, each
  written as a ROS parameters file) as `clutch-sim simulate` processes, N at a time;
- a longer sweep of `--cost-runs` runs, for its own cost alone.
Both are whole commands timed by wall clock, start-up included: runs/s. With --closed-loop,
each again with the example controller (clutch_sim.control.closed_loop:
engagement_controller) in the loop on a scenario without normal_force.
Targets: the sweep reaches at least 0.9 x the simulate processes' runs/s (ratio of the
medians); its own cost, the parent's CPU time plus the workers' CPU time outside the runs,
is under 5 % of the sweep's CPU time (median over the rounds). That cost is a start-up
(interpreter, imports, the pool's workers) and a part per run, so its share falls with the
sweep's length: both sweeps' shares are printed, and the two parts fitted to them.
"""

import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

from clutch_sim.config.params_file import load_params
from clutch_sim.sweep.sampling import run_values
from clutch_sim.sweep.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "config" / "cone_clutch.yaml"
SCENARIO = ROOT / "config" / "scenarios" / "engagement.yaml"
CONTROLLER = "clutch_sim.control.closed_loop:engagement_controller"
# The engagement scenario's start without its normal force: the controller commands it.
CLOSED_LOOP_SCENARIO = {"duration": 1.0,
                        "initial": {"base_speed": 200.0, "follower_speed": 0.0, "locked": False}}
TARGET_RATIO = 0.9  # of the simulate processes' runs/s
TARGET_OWN_COST = 0.05  # of the sweep's CPU time
TIMEOUT_S = 600  # per command: a hang fails the bench instead of stalling it

# `clutch-sim sweep` through the CLI's main() in this child, its run_one timed in the
# worker (pebble forks the workers, so they find `timed_run_one` in this __main__). Prints
# the CPU seconds of this process and of its reaped workers as JSON.
SWEEP_CHILD = """
import json, os, resource, sys, time
import msg_adapters.cli.sweep as cli_sweep
from msg_adapters.cli.main import main
untimed_run_one = cli_sweep.run_one
run_times_dir = sys.argv[1]

def timed_run_one(spec, index):
    start = time.process_time()
    result = untimed_run_one(spec, index)
    cpu_s = time.process_time() - start
    with open(os.path.join(run_times_dir, str(os.getpid())), "a") as times:
        times.write(f"{index} {cpu_s!r}\\n")
    return result

cli_sweep.run_one = timed_run_one
code = main(sys.argv[2:])
if code:
    raise SystemExit(code)
cpu_s = {who: usage.ru_utime + usage.ru_stime for who, usage in
         (("parent", resource.getrusage(resource.RUSAGE_SELF)),
          ("workers", resource.getrusage(resource.RUSAGE_CHILDREN)))}
print(json.dumps(cpu_s))
"""


def write_inputs(work: Path, runs: int, closed_loop: bool) -> tuple[Path, list[Path]]:
    """A sweep's spec of `runs` runs and each run's parameters file (the nominal parameters
    with the run's values), in `work`."""
    scenario = SCENARIO
    if closed_loop:
        scenario = work / "closed_loop_scenario.yaml"
        scenario.write_text(yaml.safe_dump(CLOSED_LOOP_SCENARIO), encoding="utf-8")
    spec_document = {"params": str(PARAMS), "scenario": str(scenario), "runs": runs, "seed": 7,
                     "vary": {"friction.kinetic_coefficient": {"uniform": [0.25, 0.35]}},
                     "metrics": ["lock_time", "heat", "final_speeds"], "keep": "none"}
    if closed_loop:
        spec_document["controller"] = CONTROLLER
    spec_path = work / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(spec_document), encoding="utf-8")
    spec = load_spec(spec_path)
    nominal = load_params(PARAMS)
    params_files = []
    for index in range(runs):
        params = nominal.replace(run_values(spec, index))
        path = work / f"params_{index}.yaml"
        document = {"/**": {"ros__parameters": nested(params.to_dict())}}
        path.write_text(yaml.safe_dump(document), encoding="utf-8")
        params_files.append(path)
    return spec_path, params_files


def nested(values: dict[str, object]) -> dict:
    """{'a.b': 1} -> {'a': {'b': 1}}: a parameters file's layout."""
    tree: dict = {}
    for name, value in values.items():
        *sections, leaf = name.split(".")
        branch = tree
        for section in sections:
            branch = branch.setdefault(section, {})
        branch[leaf] = value
    return tree


def sweep(spec_path: Path, work: Path, runs: int, workers: int) -> dict:
    """One `clutch-sim sweep`: its wall seconds, the parent's and workers' CPU seconds, the
    sum of the runs' own CPU seconds and the lock times it tabulated."""
    out, run_times = Path(tempfile.mkdtemp(dir=work)) / "out", Path(tempfile.mkdtemp(dir=work))
    command = [sys.executable, "-c", SWEEP_CHILD, str(run_times), "sweep", str(spec_path),
               "--out", str(out), "--workers", str(workers), "--quiet"]
    start = time.perf_counter()
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT_S)
    wall_s = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"sweep: exit code {result.returncode}\n{result.stderr}")
    cpu_s = json.loads(result.stdout.splitlines()[-1])
    run_cpu_s = {}
    for times in run_times.iterdir():
        for line in times.read_text(encoding="utf-8").splitlines():
            index, seconds = line.split()
            run_cpu_s[int(index)] = float(seconds)
    if sorted(run_cpu_s) != list(range(runs)):
        raise SystemExit(f"sweep: the timed run_one ran {len(run_cpu_s)} of {runs} runs: "
                         "msg_adapters.cli.sweep no longer runs its module's run_one")
    with open(out / "results.csv", encoding="utf-8") as table:
        rows = list(csv.DictReader(table))
    failed = [row["index"] for row in rows if row["failure"]]
    if failed:
        raise SystemExit(f"sweep: runs {', '.join(failed)} failed; not the runs to measure")
    return {"wall_s": wall_s, "parent_cpu_s": cpu_s["parent"], "workers_cpu_s": cpu_s["workers"],
            "runs_cpu_s": sum(run_cpu_s.values()),
            "lock_times": [float(row["lock_time"]) for row in rows]}


def simulate_all(params_files: list[Path], scenario: Path, workers: int,
                 closed_loop: bool) -> dict:
    """The runs as `clutch-sim simulate` processes, `workers` at a time: wall seconds and
    each run's lock time from its summary."""
    def simulate(params_file: Path) -> float:
        command = [sys.executable, "-m", "msg_adapters.cli", "simulate", "--params",
                   str(params_file), "--scenario", str(scenario), "--quiet"]
        if closed_loop:
            command += ["--controller", CONTROLLER]
        result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True,
                                timeout=TIMEOUT_S)
        if result.returncode != 0:
            raise SystemExit(f"simulate {params_file}: exit code {result.returncode}\n"
                             f"{result.stderr}")
        lock = [line.split()[2] for line in result.stdout.splitlines()
                if line.startswith("lock at")]
        return float(lock[0])

    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=workers) as pool:
        lock_times = list(pool.map(simulate, params_files))
    return {"wall_s": time.perf_counter() - start, "lock_times": lock_times}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=16, help="runs of 1 s simulated per case")
    parser.add_argument("--cost-runs", type=int, default=320,
                        help="runs of the longer sweep measured for its own cost")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2,
                        help="the sweep's workers, and the simulate processes at a time")
    parser.add_argument("--closed-loop", action="store_true",
                        help="also measure each with the example controller in the loop")
    args = parser.parse_args()
    if not 0 < args.runs < args.cost_runs:
        parser.error("--cost-runs must exceed --runs, and --runs be at least 1: the fit "
                     "takes two sweep lengths")
    loops = [False, True] if args.closed_loop else [False]
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(scratch)
        inputs = {}
        for closed in loops:
            for runs in (args.runs, args.cost_runs):
                where = work / f"{closed}_{runs}"
                where.mkdir()
                spec_path, params_files = write_inputs(where, runs, closed)
                inputs[closed, runs] = spec_path, params_files, load_spec(spec_path).scenario_path
        # (kind, closed loop, runs): the measurements of a round, their order alternating.
        cases = [(kind, closed, runs) for closed in loops
                 for kind, runs in (("sweep", args.runs), ("simulate", args.runs),
                                    ("sweep", args.cost_runs))]
        results = {case: [] for case in cases}
        for round_ in range(args.rounds):
            for kind, closed, runs in cases if round_ % 2 == 0 else cases[::-1]:
                spec_path, params_files, scenario = inputs[closed, runs]
                if kind == "sweep":
                    measured = sweep(spec_path, work, runs, args.workers)
                else:
                    measured = simulate_all(params_files, scenario, args.workers, closed)
                results[kind, closed, runs].append(measured)
    report(results, loops, args)


def report(results: dict, loops: list[bool], args: argparse.Namespace) -> None:
    print(f"runs of 1 s simulated (engagement, friction.kinetic_coefficient uniform "
          f"0.25..0.35), {args.workers} at a time, {args.rounds} rounds")
    print(f"{'case':44} {'median runs/s':>14} {'min':>7} {'max':>7}")
    for (kind, closed, runs), measured in results.items():
        rates = [runs / m["wall_s"] for m in measured]
        what = (f"sweep --workers {args.workers}" if kind == "sweep"
                else f"simulate, {args.workers} at a time")
        what += f", {runs} runs, {'closed' if closed else 'open'} loop"
        print(f"{what:44} {statistics.median(rates):14.2f} {min(rates):7.2f} {max(rates):7.2f}")
    for closed in loops:
        loop = "closed loop" if closed else "open loop"
        sweeps = results["sweep", closed, args.runs]
        simulates = results["simulate", closed, args.runs]
        mismatch = [index for index, (a, b) in enumerate(zip(sweeps[0]["lock_times"],
                                                             simulates[0]["lock_times"],
                                                             strict=True))
                    if abs(a - b) > 1e-4]  # simulate prints the lock time to 0.1 ms
        if mismatch:
            raise SystemExit(f"{loop}: runs {mismatch} lock at other times in simulate than "
                             "in the sweep: not the same parameter sets")
        ratio = (statistics.median(args.runs / m["wall_s"] for m in sweeps)
                 / statistics.median(args.runs / m["wall_s"] for m in simulates))
        verdict = "meets" if ratio >= TARGET_RATIO else "MISSES"
        print(f"{loop}: sweep / simulate runs/s {ratio:.3f} (ratio of medians, target >= "
              f"{TARGET_RATIO}): {verdict}")
        own_s = {}
        for runs in (args.runs, args.cost_runs):
            measured = results["sweep", closed, runs]
            median = {key: statistics.median(m[key] for m in measured)
                      for key in ("parent_cpu_s", "workers_cpu_s", "runs_cpu_s")}
            own_s[runs] = statistics.median(own_cpu_s(m) for m in measured)
            shares = [own_cpu_s(m) / (m["parent_cpu_s"] + m["workers_cpu_s"]) for m in measured]
            share = statistics.median(shares)
            verdict = "meets" if share < TARGET_OWN_COST else "MISSES"
            print(f"  {runs} runs, CPU (medians): parent {median['parent_cpu_s']:.3f} s, workers "
                  f"{median['workers_cpu_s']:.3f} s, of which the runs "
                  f"{median['runs_cpu_s']:.3f} s ({median['runs_cpu_s'] / runs * 1e3:.1f} ms "
                  "a run)")
            print(f"  {loop}, {runs} runs: the sweep's own cost {share * 100:.1f} % of its CPU "
                  f"time (median; {min(shares) * 100:.1f} to {max(shares) * 100:.1f} %, target "
                  f"< {TARGET_OWN_COST * 100:g} %): {verdict}")
        per_run_s = (own_s[args.cost_runs] - own_s[args.runs]) / (args.cost_runs - args.runs)
        start_up_s = own_s[args.runs] - per_run_s * args.runs
        run_s = statistics.median(m["runs_cpu_s"] / args.cost_runs
                                  for m in results["sweep", closed, args.cost_runs])
        # share(n) = (start_up + n per_run) / (start_up + n (per_run + run)) < target
        margin_s = TARGET_OWN_COST * (per_run_s + run_s) - per_run_s
        if per_run_s <= 0:  # the noise of sweeps too short to tell
            below = "none, the fitted cost per run is not positive"
        elif margin_s > 0:
            below = f"under {TARGET_OWN_COST * 100:g} % from {start_up_s / margin_s:,.0f} runs on"
        else:
            below = f"never under {TARGET_OWN_COST * 100:g} %"
        print(f"  {loop}: own cost fitted to both: {start_up_s:.3f} s at start-up + "
              f"{per_run_s * 1e3:.2f} ms a run ({per_run_s / run_s * 100:.1f} % of a run); "
              f"projection (not a measurement): {below}")


def own_cpu_s(measured: dict) -> float:
    """The sweep's own CPU seconds: the parent's, and the workers' outside the runs."""
    return measured["parent_cpu_s"] + measured["workers_cpu_s"] - measured["runs_cpu_s"]

if __name__ == "__main__":
    main()
