"""Speed of `clutch-sim simulate` on the default scenario, with and without --record.

Run: python bench/simulate_record.py [--repeats 7]
Times the run itself in-process (interpreter and ROS import start-up excluded, they are
listed separately), alternating the two cases so machine noise hits both alike. Target:
with recording, at least 20 x faster than real time at step 10 kHz, publish 1 kHz.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import msg_adapters.ros_env  # noqa: F401
from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import run_scenario, scenario_params, settle_heap
from clutch_sim.run.scenario import load_scenario
from msg_adapters.cli.simulate import start_recorder

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "config" / "scenarios" / "engagement.yaml"
TARGET_SPEEDUP = 20.0


def run_once(record: bool, work_dir: Path, index: int) -> tuple[float, float]:
    """(wall seconds, CPU seconds of this process) of one run."""
    params = load_params(ROOT / "config" / "cone_clutch.yaml")
    scenario = load_scenario(SCENARIO)
    observers = []
    recorder = None
    if record:
        args = type("Args", (), {"record": work_dir / f"bag{index}", "overwrite": False})
        recorder = start_recorder(args, scenario_params(params, scenario), scenario)
        observers.append(recorder.headless_observer())
    settle_heap()  # as clutch-sim simulate does before its run
    start, start_cpu = time.perf_counter(), time.process_time()
    run_scenario(params, scenario, *observers)
    if recorder:
        recorder.close()
    return time.perf_counter() - start, time.process_time() - start_cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    duration_s = load_scenario(SCENARIO).duration_s
    times = {False: [], True: []}
    with tempfile.TemporaryDirectory() as work:
        for index in range(args.repeats):
            for record in (False, True):
                times[record].append(run_once(record, Path(work), index))
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "msg_adapters.cli", "simulate", "--scenario",
                        str(SCENARIO), "--record", str(Path(work) / "cli")], check=True,
                       capture_output=True)
        whole_command_s = time.perf_counter() - start
    print(f"default scenario: {duration_s:g} s simulated, step 10 kHz, publish 1 kHz")
    medians = {}
    for record, label in ((False, "simulate"), (True, "simulate --record")):
        wall = statistics.median(t for t, _ in times[record])
        cpu = statistics.median(c for _, c in times[record])
        medians[record] = wall
        print(f"{label:20} median wall {wall * 1e3:6.1f} ms = {duration_s / wall:5.1f} x real "
              f"time; CPU {cpu * 1e3:6.1f} ms = {duration_s / cpu:5.1f} x")
    print(f"recording costs {medians[True] / medians[False]:.2f} x the plain run (wall)")
    print(f"whole command with start-up: {whole_command_s:.2f} s")
    speedup = duration_s / medians[True]
    verdict = "meets" if speedup >= TARGET_SPEEDUP else "MISSES"
    print(f"simulate --record {verdict} the {TARGET_SPEEDUP:g} x real time target")


if __name__ == "__main__":
    main()
