"""Reading bags back at the scale of a test day: `clutch-sim review` (with and without
--plot), `resimulate` and `replay` against rosbags and the mcap library reading the same
bag, and `simulate --record` of the run that made it; wall time and peak RSS of each, as a
separate process, the cases interleaved so machine noise hits them alike.

Run: python bench/review_bag.py [--durations 60 300] [--repeats 3] [--replay]
     [--dct 600] [--impaired 60 300] [--memory-only]
Bags: a single clutch engaging, locking, breaking away and releasing every 3 s (the
shipped lock_and_breakaway scenario, repeated, a reset before each), and with --dct a DCT
launch and upshift every 1.5 s (dct_upshift.yaml on config/drivelines/dct.yaml); with
--impaired the single clutch's bag with config/impairments/realistic_sensors.yaml and a
joint_states link delaying 2 periods and dropping 1 % (so review reads every tick's exact
states from `truth/states/joint_states`); made once per duration with
`clutch-sim simulate --record`.

Targets (issue 22): review >= 5 x faster than rosbags iterating and deserializing the same
bag; resimulate <= 1.5 x simulate --record; peak RSS <= 400 MB for a one-hour single-clutch
bag and a 10-minute DCT bag, and within 10 % + 20 MB between a 1-minute and a 5-minute bag.
"""

import argparse
import importlib.metadata
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
ROSBAGS_VERSION = "0.11.9"  # the version the figures in bench/README.md were taken with
SINGLE_CYCLE = ROOT / "config" / "scenarios" / "lock_and_breakaway.yaml"
CYCLE_S = 3.0
DCT_CYCLE = ROOT / "config" / "drivelines" / "scenarios" / "dct_upshift.yaml"
DCT_CYCLE_S = 1.5
REALISTIC = ROOT / "config" / "impairments" / "realistic_sensors.yaml"

ROSBAGS_READ = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
with AnyReader([Path(sys.argv[1])]) as reader:
    for connection, _, raw in reader.messages():
        reader.deserialize(raw, connection.msgtype)
"""
MCAP_ITERATE = """
import sys
from mcap.reader import make_reader
from clutch_sim.bag.layout import find_mcap_file
with open(find_mcap_file(sys.argv[1]), "rb") as stream:
    for _ in make_reader(stream).iter_messages(log_time_order=False):
        pass
"""


def shifted(profile: list[list[float]], cycles: int, period_s: float) -> list[list[float]]:
    """A profile of one cycle repeated `cycles` times."""
    return [[round(t + k * period_s, 9), v] for k in range(cycles) for t, v in profile]


def cycles_of(document: dict, duration_s: float, period_s: float) -> dict:
    """A scenario of one cycle (inputs as profiles) repeated for `duration_s`, the plant
    reset to its initial state at the start of every cycle (so speeds and temperatures stay
    those of one cycle, and the events topic has a message each)."""
    cycles = int(duration_s // period_s) + 1
    inputs = {name: shifted(profile, cycles, period_s) if isinstance(profile, list) else profile
              for name, profile in document["inputs"].items()}
    events = [{"time": round(k * period_s, 9), "action": "reset"} for k in range(1, cycles)
              if k * period_s < duration_s]
    return {**document, "duration": duration_s, "inputs": inputs, "events": events}


def single_clutch_scenario(duration_s: float) -> dict:
    """The shipped lock_and_breakaway scenario (lock, break away, lock again, release), its
    3 s repeated."""
    return cycles_of(yaml.safe_load(SINGLE_CYCLE.read_text()), duration_s, CYCLE_S)


def dct_scenario(duration_s: float) -> dict:
    """The shipped DCT upshift (launch in first, power-on upshift to second), its 1.5 s
    repeated."""
    document = yaml.safe_load(DCT_CYCLE.read_text())
    document.pop("params", None)  # given on the command line
    return cycles_of(document, duration_s, DCT_CYCLE_S)


def impaired_params(work: Path) -> list[str]:
    """--params of realistic_sensors.yaml with a joint_states link (delay and drops) added."""
    document = yaml.safe_load(REALISTIC.read_text())
    impairments = document["/**"]["ros__parameters"]["impairments"]
    impairments["names"].append("joint_link")
    impairments["joint_link"] = {"topic": "joint_states", "delay": 0.002, "drop_rate": 0.01,
                                 "seed": 5}
    path = work / "impaired_params.yaml"
    path.write_text(yaml.safe_dump(document))
    return ["--params", str(path)]


def measured(command: list[str], env: dict | None = None) -> tuple[float, float]:
    """(wall seconds, peak RSS MB) of one run of `command` as a child process."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               env=env)
    _, status, usage = os.wait4(process.pid, 0)
    wall_s = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:  # resimulate too: a deviation is a failure here
        raise SystemExit(f"{' '.join(command)} failed: {process.stderr.read().decode()}")
    return wall_s, usage.ru_maxrss / 1024


def clutch_sim(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.cli", *arguments]


def cases(bag: Path, scenario: Path, params: list[str], work: Path, replay: bool,
          memory_only: bool) -> dict[str, list[str]]:
    plot = work / f"{bag.name}.png"
    every = {
        "review": clutch_sim("review", str(bag), "--quiet"),
        "review --plot": clutch_sim("review", str(bag), "--plot", str(plot), "--quiet"),
        "resimulate": clutch_sim("resimulate", str(bag), "--quiet"),
    }
    if replay:
        every["replay (as fast as it goes)"] = clutch_sim(
            "replay", str(bag), "--rate", "1e6", "--wait-for-subscribers", "0", "--quiet")
    if memory_only:
        return every
    return {
        "rosbags: iterate and deserialize": [sys.executable, "-c", ROSBAGS_READ, str(bag)],
        "mcap: iterate, no decoding": [sys.executable, "-c", MCAP_ITERATE, str(bag)],
        **every,
        "simulate --record": clutch_sim("simulate", "--scenario", str(scenario), *params,
                                        "--record", str(work / "again"), "--overwrite",
                                        "--quiet"),
    }


def make_bag(name: str, document: dict, params: list[str], work: Path) -> tuple[Path, Path]:
    scenario = work / f"{name}.yaml"
    scenario.write_text(yaml.safe_dump(document))
    bag = work / name
    print(f"making {name} ({document['duration']:g} s) ...", flush=True)
    measured(clutch_sim("simulate", "--scenario", str(scenario), *params, "--record",
                        str(bag), "--quiet"))
    return bag, scenario


def bag_facts(bag: Path) -> str:
    from clutch_sim.bag.stream import BagStream

    stream = BagStream(bag)
    return (f"{sum(stream.message_counts.values()):,} messages, "
            f"{stream.path.stat().st_size / 1e6:.0f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[60.0, 300.0],
                        help="single-clutch bag lengths, s")
    parser.add_argument("--dct", type=float, nargs="*", default=[],
                        help="DCT bag lengths, s")
    parser.add_argument("--impaired", type=float, nargs="*", default=[],
                        help="impaired single-clutch bag lengths, s")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--replay", action="store_true", help="also time replay")
    parser.add_argument("--memory-only", action="store_true",
                        help="only the clutch_sim commands (for hour-long bags)")
    args = parser.parse_args()
    found = importlib.metadata.version("rosbags")
    if found != ROSBAGS_VERSION:
        raise SystemExit(f"rosbags {ROSBAGS_VERSION} expected, found {found}")
    # replay publishes: on the caller's ROS_DOMAIN_ID, never beyond this machine
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    dct_params = ["--params", str(ROOT / "config" / "drivelines" / "dct.yaml")]
    with tempfile.TemporaryDirectory() as work_dir:
        work = Path(work_dir)
        bags = [(*make_bag(f"single_{d:g}s", single_clutch_scenario(d), [], work), [])
                for d in args.durations]
        bags += [(*make_bag(f"dct_{d:g}s", dct_scenario(d), dct_params, work), dct_params)
                 for d in args.dct]
        impaired = impaired_params(work) if args.impaired else []
        bags += [(*make_bag(f"impaired_{d:g}s", single_clutch_scenario(d), impaired, work),
                  impaired) for d in args.impaired]
        for bag, scenario, params in bags:
            runs = cases(bag, scenario, params, work, args.replay, args.memory_only)
            results = {name: [] for name in runs}
            for _ in range(args.repeats):
                for name, command in runs.items():
                    results[name].append(measured(command, env))
            print(f"\n{bag.name}: {bag_facts(bag)}; median of {args.repeats}, "
                  f"{sys.executable}")
            print(f"{'case':36} {'wall s':>8} {'peak RSS MB':>12}")
            medians = {}
            for name, values in results.items():
                wall_s = statistics.median(v[0] for v in values)
                rss_mb = statistics.median(v[1] for v in values)
                medians[name] = wall_s
                print(f"{name:36} {wall_s:8.2f} {rss_mb:12.0f}")
            if "simulate --record" in medians:
                rosbags_s = medians["rosbags: iterate and deserialize"]
                print(f"rosbags / review: {rosbags_s / medians['review']:.1f} x (target >= 5); "
                      f"resimulate / simulate --record: "
                      f"{medians['resimulate'] / medians['simulate --record']:.2f} x "
                      "(target <= 1.5)")


if __name__ == "__main__":
    main()
