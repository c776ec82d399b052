"""Plant steps/s of this tree against an earlier commit, side by side in one run.

Run: python bench/steps_vs_commit.py --baseline <commit> [--case single|four-shafts]
         [--rounds 9] [--seconds 1.0]
The earlier commit's `clutch_sim/` is taken with `git archive` into a temporary directory;
each round measures both trees once, in alternating order, each in a fresh interpreter, on
one case:
- single (the default): bench/model_steps.py's fixed friction case (a slipping clutch, force
  20 N, base at 150 rad/s); the verdict is the single clutch's 10 % budget;
- four-shafts: bench/driveline_steps.py's 4 shafts and 3 clutches locking and unlocking, as
  that script measures it (this tree's bench code, each tree's clutch_sim).
Prints the median steps/s of each tree and the ratio of the medians.
"""

import argparse
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_RATIO = 0.90  # the single clutch may lose at most 10 % of its steps/s

MEASURE_SINGLE = """
import sys, time
from clutch_sim.config.params_file import load_params
from clutch_sim.model.plant import ClutchPlant, Inputs
from clutch_sim.run.headless import settle_heap
params = load_params("config/cone_clutch.yaml", {"initial.base_speed": 150.0})
plant = ClutchPlant(params)
plant.set_inputs(Inputs(normal_force_n=20.0))
settle_heap()
steps, start = 0, time.perf_counter()
while time.perf_counter() - start < float(sys.argv[1]):
    plant.advance(1000)
    steps += 1000
print(steps / (time.perf_counter() - start))
"""
MEASURE_FOUR_SHAFTS = f"""
import sys
sys.path.insert(0, {str(ROOT / "bench")!r})
from driveline_steps import Transitions, four_shafts
four_shafts(0.0, Transitions(3))  # one cycle first: numpy's import is the interpreter's, once
print(four_shafts(float(sys.argv[1]), Transitions(3)))
"""
MEASURES = {"single": MEASURE_SINGLE, "four-shafts": MEASURE_FOUR_SHAFTS}


def extract(commit: str, into: Path) -> None:
    archive = subprocess.run(["git", "archive", commit, "clutch_sim", "config"], cwd=ROOT,
                             capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")


def steps_per_second(tree: Path, case: str, seconds: float) -> float:
    result = subprocess.run([sys.executable, "-c", MEASURES[case], str(seconds)], cwd=tree,
                            env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
                            capture_output=True, text=True, check=True, timeout=120)
    return float(result.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline", required=True, help="the earlier commit")
    parser.add_argument("--case", choices=sorted(MEASURES), default="single")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--seconds", type=float, default=1.0, help="per measurement")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        baseline = Path(scratch)
        extract(args.baseline, baseline)
        results = {"baseline": [], "this tree": []}
        trees = {"baseline": baseline, "this tree": ROOT}
        for round_ in range(args.rounds):
            order = ("baseline", "this tree") if round_ % 2 == 0 else ("this tree", "baseline")
            for name in order:
                results[name].append(steps_per_second(trees[name], args.case, args.seconds))
    before, after = (statistics.median(results[n]) for n in ("baseline", "this tree"))
    print(f"{'tree':12} {'median steps/s':>15} {'min':>10} {'max':>10}")
    for name, values in results.items():
        print(f"{name:12} {statistics.median(values):15,.0f} {min(values):10,.0f} "
              f"{max(values):10,.0f}")
    ratio = after / before
    if args.case == "single":
        verdict = "keeps" if ratio >= TARGET_RATIO else "LOSES"
        print(f"this tree {verdict} the single clutch's speed within 10 % of "
              f"{args.baseline}: ratio of medians {ratio:.3f}")
    else:
        print(f"this tree against {args.baseline}, {args.case}: ratio of medians {ratio:.3f}")


if __name__ == "__main__":
    main()
