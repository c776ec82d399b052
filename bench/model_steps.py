"""Internal model steps per second for each friction model and the conserving-port linkage.

Run: python bench/model_steps.py [--seconds 1.0] [--repeats 5]
Each case steps a clutch pressed with 20 N against a base spinning at 150 rad/s, so the
friction lookup and the slip branch run on every step until it locks (fixed friction: after
about 55,000 steps, 5.5 s simulated; a long measurement then mixes in the cheaper locked
steps); prints the median of the repeats and its ratio to the fixed-friction case, all
measured side by side in one run on one core.
"""

import argparse
import statistics
import time

from clutch_sim.config.params_file import load_params
from clutch_sim.model.plant import ClutchPlant, Inputs
from clutch_sim.run.headless import settle_heap

CASES = {
    "fixed": "config/cone_clutch.yaml",
    "velocity (smooth)": "config/friction_velocity.yaml",
    "temperature (linear)": "config/friction_temperature.yaml",
    "temperature_velocity (smooth)": "config/friction_temperature_velocity.yaml",
    "conserving_port linkage": "config/conserving_port.yaml",
}
TARGET_FIXED_STEPS_S = 100_000


def steps_per_second(params_path: str, seconds: float) -> float:
    # A small force keeps the clutch slipping, inside the tables, for the whole measurement.
    params = load_params(params_path, {"initial.base_speed": 150.0})
    plant = ClutchPlant(params)
    plant.set_inputs(Inputs(normal_force_n=20.0, shift_force_n=20.0))
    settle_heap()  # as the node and clutch-sim simulate do
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        plant.advance(1000)
        steps += 1000
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="per measurement")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = {name: [] for name in CASES}
    for _ in range(args.repeats):  # interleaved, so machine noise hits every case alike
        for name, path in CASES.items():
            results[name].append(steps_per_second(path, args.seconds))
    fixed = statistics.median(results["fixed"])
    print(f"{'case':32} {'median steps/s':>15} {'vs fixed':>9}")
    for name, values in results.items():
        median = statistics.median(values)
        print(f"{name:32} {median:15,.0f} {median / fixed:9.2f}")
    verdict = "meets" if fixed >= TARGET_FIXED_STEPS_S else "MISSES"
    print(f"fixed friction {verdict} the {TARGET_FIXED_STEPS_S:,} steps/s target")


if __name__ == "__main__":
    main()
