"""Plant steps/s of this tree against an earlier commit, side by side in one run.

Run: python bench/steps_vs_commit.py --baseline <commit>
         [--case single|four-shafts|transmission] [--rounds 9] [--seconds 1.0]
The earlier commit's `clutch_sim/` is taken with `git archive` into a temporary directory;
each round measures both trees once, in alternating order, each in a fresh interpreter, on
one case:
- single (the default): bench/model_steps.py's fixed friction case (a slipping clutch, force
  20 N, base at 150 rad/s); the verdict is the single clutch's 10 % budget;
- four-shafts: bench/driveline_steps.py's 4 shafts and 3 clutches locking and unlocking, as
  that script measures it (this tree's bench code, each tree's clutch_sim); the verdict is
  the 95 % the general driveline keeps of the earlier commit's;
- transmission: four-shafts, and in every round also this tree's transmission case
  (driveline_steps.py's TRANSMISSION: a planetary, a brake, a one-way clutch and a spring,
  every one locking and releasing each cycle), whose verdict is at least 0.5 x this tree's
  four-shaft steps/s in the same run.
Prints the median steps/s of each measurement and the ratios of the medians.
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
FOUR_SHAFT_TARGET_RATIO = 0.95  # the general driveline may lose at most 5 %
TRANSMISSION_TARGET_RATIO = 0.5  # of the four-shaft case's steps/s, in the same tree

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
MEASURE_CYCLED = """
import sys
sys.path.insert(0, {bench!r})
from driveline_steps import Transitions, {case}
{case}(0.0, Transitions(3))  # one cycle first: numpy's import is the interpreter's, once
transitions = Transitions(3)
rate = {case}(float(sys.argv[1]), transitions)
if not (all(transitions.locks) and all(transitions.unlocks)):
    raise SystemExit("not every clutch locked and released: the case is not what it claims")
print(rate)
"""
MEASURES = {"single": MEASURE_SINGLE,
            "four-shafts": MEASURE_CYCLED.format(bench=str(ROOT / "bench"), case="four_shafts"),
            "transmission": MEASURE_CYCLED.format(bench=str(ROOT / "bench"),
                                                  case="transmission")}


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
        case = "four-shafts" if args.case == "transmission" else args.case
        # (name, tree, case): the measurements of a round, their order alternating.
        measured = [("baseline", baseline, case), ("this tree", ROOT, case)]
        if args.case == "transmission":
            measured.append(("this tree, transmission", ROOT, "transmission"))
        results = {name: [] for name, _, _ in measured}
        for round_ in range(args.rounds):
            for name, tree, what in measured if round_ % 2 == 0 else measured[::-1]:
                results[name].append(steps_per_second(tree, what, args.seconds))
    medians = {name: statistics.median(values) for name, values in results.items()}
    print(f"{'measurement':24} {'median steps/s':>15} {'min':>10} {'max':>10}")
    for name, values in results.items():
        print(f"{name:24} {medians[name]:15,.0f} {min(values):10,.0f} {max(values):10,.0f}")
    ratio = medians["this tree"] / medians["baseline"]
    target, what = ((TARGET_RATIO, "the single clutch's") if case == "single"
                    else (FOUR_SHAFT_TARGET_RATIO, "the four-shaft case's"))
    verdict = "keeps" if ratio >= target else "LOSES"
    print(f"this tree {verdict} {what} speed within {(1 - target) * 100:.0f} % of "
          f"{args.baseline}: ratio of medians {ratio:.3f}")
    if args.case == "transmission":
        ratio = medians["this tree, transmission"] / medians["this tree"]
        verdict = "meets" if ratio >= TRANSMISSION_TARGET_RATIO else "MISSES"
        print(f"the transmission case {verdict} {TRANSMISSION_TARGET_RATIO} x the four-shaft "
              f"case's steps/s in this tree: ratio of medians {ratio:.3f}")


if __name__ == "__main__":
    main()
