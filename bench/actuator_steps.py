"""Internal model steps per second of a slipping single clutch: actuator models vs the ideal.

Run: python bench/actuator_steps.py [--seconds 1.0] [--repeats 5]
Six cases, measured side by side in one run on one core, the repeats interleaved (in
alternating order) so machine noise hits every case alike; prints the median of the repeats
and its ratio to the ideal clutch of the same command:
- three actuators, `actuator.model` ideal (normal_force), hydraulic (pressure_command) and
  electromechanical (position_command), each commanded so that its normal force is FORCE_N
  in steady state (the hydraulic pressure and the servo travel are worked out from the
  actuator's kiss pressure and force curve);
- two commands: held over the whole measurement, and varying every publish period (a sine
  of SINE_PERIODS publish periods, the force FORCE_N +- SINE_AMPLITUDE), so the actuator
  never settles and its shortcut for a settled state cannot flatter it; the ideal clutch
  gets the same sine as its normal force. Each case goes through the same loop: new inputs
  (`set_inputs`, the command varying or the same object held) every publish period, then the
  period's steps.
The plant (SETUP): fixed friction, a drive torque on the base against the base's damping and
the follower's damping as its load, so the shafts run at about 190 and 55 rad/s and the
clutch slips by about 135 rad/s for ever; the ambient conductance keeps its temperature
bounded over any length of run. Every measurement starts after WARMUP_S simulated (untimed)
from speeds near the steady ones, so the hydraulic piston has filled and both actuators are
in contact.
Checked, not assumed: after the measurements, each case is replayed untimed (the model is
deterministic) over its warm-up and its longest measurement, one step at a time, and the
script fails unless after every step the clutch slips (never locked) and, for the actuator
cases, the actuator is in contact with a positive force; the ranges of force and slip are
printed. Also printed: whether a held actuator had settled (its shortcut taken) by the end.
Target (the issue): with fixed friction and both slipping throughout, a hydraulic or
electromechanical single clutch does at least 0.6 x the ideal clutch's steps/s.
"""

import argparse
import math
import os
import statistics
import sys

from clutch_sim.config.params_file import load_params
from clutch_sim.model.actuator import IN_CONTACT
from clutch_sim.model.plant import ClutchPlant, Inputs

# Shared helpers live next to this script (sys.path[0] when it is run as a script).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from driveline_steps import BLOCK_STEPS, timed_steps

TARGET_RATIO = 0.6
FORCE_N = 600.0  # steady normal force of every case
SINE_AMPLITUDE = 0.3  # of FORCE_N
SINE_PERIODS = 100  # publish periods per sine cycle: 0.1 s at the default 1 kHz
WARMUP_S = 1.0
DRIVE_TORQUE_NM = 150.0
SETUP = {
    "friction.model": "fixed",
    "plant.base_damping": 0.5,  # base: (150 - 55 N m) / 0.5 = 190 rad/s
    "plant.follower_damping": 1.0,  # follower: 55 N m / 1.0 = 55 rad/s
    "plant.drive_torque": DRIVE_TORQUE_NM,
    "initial.base_speed": 190.0,
    "initial.follower_speed": 55.0,
    "thermal.ambient_conductance": 50.0,  # 7.4 kW of slip power: about 150 K above ambient
}
MODELS = ("ideal", "hydraulic", "electromechanical")
COMMANDS = ("held", "varying")


def make_plant(model: str) -> ClutchPlant:
    return ClutchPlant(load_params("config/cone_clutch.yaml",
                                   {**SETUP, "actuator.model": model}))


def command_for(plant: ClutchPlant, force_n: float) -> Inputs:
    """The inputs under which the plant's actuator settles at `force_n`."""
    params = plant.params
    model = params["actuator.model"]
    if model == "ideal":
        return Inputs(normal_force_n=force_n, drive_torque_nm=DRIVE_TORQUE_NM)
    if model == "hydraulic":  # in contact: F = A (p_c - p_kiss), and p_c settles at the command
        command = (plant.actuator.kiss_pressure_pa
                   + force_n / params["actuator.hydraulic.piston_area"])
    else:  # the spring curve's travel at that force, linear between its points, plus the wear
        travels = params["actuator.electromechanical.travel_vector"]
        forces = params["actuator.electromechanical.force_vector"]
        k = next(k for k in range(1, len(forces)) if forces[k] >= force_n)
        share = (force_n - forces[k - 1]) / (forces[k] - forces[k - 1])
        command = (travels[k - 1] + share * (travels[k] - travels[k - 1])
                   + plant.actuator.wear_m)
    return Inputs(actuator_command=command, drive_torque_nm=DRIVE_TORQUE_NM)


def commands_for(plant: ClutchPlant, command: str) -> tuple[Inputs, ...]:
    """One Inputs per publish period, cycled: one held, or one sine cycle varying."""
    if command == "held":
        return (command_for(plant, FORCE_N),)
    return tuple(command_for(plant, FORCE_N * (1.0 + SINE_AMPLITUDE
                                               * math.sin(2.0 * math.pi * k / SINE_PERIODS)))
                 for k in range(SINE_PERIODS))


class PeriodCommands:
    """The plant as timed_steps steps it: new inputs every publish period (the same object
    while held: set_inputs returns at once), then the period's steps."""

    def __init__(self, model: str, command: str):
        self.plant = make_plant(model)
        self.cycle = commands_for(self.plant, command)
        self.period_steps = round(self.plant.params["sim.step_rate"]
                                  / self.plant.params["sim.publish_rate"])
        if BLOCK_STEPS % self.period_steps:
            raise SystemExit(f"{BLOCK_STEPS} steps are not whole publish periods")
        self.periods = 0

    def advance(self, steps: int) -> None:
        plant, cycle, period_steps = self.plant, self.cycle, self.period_steps
        count, period = len(cycle), self.periods
        for _ in range(steps // period_steps):
            plant.set_inputs(cycle[period % count])
            period += 1
            plant.advance(period_steps)
        self.periods = period

    def warm_up(self) -> None:
        self.advance(round(WARMUP_S * self.plant.step_rate_hz))

    def settled(self) -> bool:
        """The actuator settled on a held command (what its shortcut asks): the valve and
        chamber exactly on it, or the servo's last move below the travel's resolution."""
        actuator, command = self.plant.actuator, self.cycle[0].actuator_command
        if hasattr(actuator, "valve_pressure_pa"):
            return actuator.valve_pressure_pa == command == actuator.pressure_pa
        return actuator.speed_m_s == 0.0


def problems(plant: ClutchPlant, in_window: bool = True) -> str:
    """Why this state is not what the measurement claims ('' if it is); the actuator may be
    filling in the warm-up, outside the window."""
    if plant.locked:
        return "the clutch locked"
    if plant.follower_speed_rad_s == plant.base_speed_rad_s:
        return "no slip"
    actuator = plant.actuator
    if in_window and actuator is not None and not (actuator.force_n > 0.0
                                                   and actuator.phase == IN_CONTACT):
        return f"the actuator is not in contact ({actuator.phase}, {actuator.force_n} N)"
    return ""


def measure(model: str, command: str, seconds: float) -> tuple[float, int]:
    """(steps/s, steps timed) of one measurement."""
    case = PeriodCommands(model, command)
    case.warm_up()
    start_periods = case.periods
    rate = timed_steps(case, seconds)
    trouble = problems(case.plant)
    if trouble:
        raise SystemExit(f"{command} command, {model}: {trouble} by the end of a measurement")
    return rate, (case.periods - start_periods) * case.period_steps


def check(model: str, command: str, steps: int) -> str:
    """Replay a case untimed over its warm-up and `steps`, checking after every step; returns
    the ranges of normal force and slip it saw (exits if a step is not as claimed)."""
    case = PeriodCommands(model, command)
    plant, cycle = case.plant, case.cycle
    warmup = round(WARMUP_S * plant.step_rate_hz)
    total = warmup + steps
    force_range, slip_range = [math.inf, -math.inf], [math.inf, -math.inf]
    for period in range(-(-total // case.period_steps)):
        plant.set_inputs(cycle[period % len(cycle)])
        for _ in range(case.period_steps):
            plant.advance(1)
            in_window = plant.steps > warmup
            trouble = problems(plant, in_window)
            if trouble:
                raise SystemExit(f"{command} command, {model}: {trouble} at step {plant.steps}")
            if not in_window:
                continue
            force = (plant.inputs.normal_force_n if plant.actuator is None
                     else plant.actuator.force_n)
            slip = abs(plant.follower_speed_rad_s - plant.base_speed_rad_s)
            for where, value in ((force_range, force), (slip_range, slip)):
                where[0], where[1] = min(where[0], value), max(where[1], value)
    return (f"normal force {force_range[0]:.1f} to {force_range[1]:.1f} N, |slip| "
            f"{slip_range[0]:.1f} to {slip_range[1]:.1f} rad/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="per measurement")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cases = [(command, model) for command in COMMANDS for model in MODELS]
    rates = {case: [] for case in cases}
    longest = dict.fromkeys(cases, 0)
    for repeat in range(args.repeats):  # interleaved, so machine noise hits every case alike
        for case in (cases if repeat % 2 == 0 else cases[::-1]):
            rate, steps = measure(case[1], case[0], args.seconds)
            rates[case].append(rate)
            longest[case] = max(longest[case], steps)

    def name(case: tuple[str, str]) -> str:
        return f"{case[0]} command: {case[1]}"

    medians = {case: statistics.median(values) for case, values in rates.items()}
    print(f"{'case':36} {'median steps/s':>15} {'min':>10} {'max':>10} {'vs ideal':>9} "
          f"{'round ratios':>13}")
    for case, values in rates.items():
        ideal = (case[0], "ideal")
        round_ratio = statistics.median(v / i for v, i in zip(values, rates[ideal],
                                                              strict=True))
        print(f"{name(case):36} {medians[case]:15,.0f} {min(values):10,.0f} "
              f"{max(values):10,.0f} {medians[case] / medians[ideal]:9.2f} "
              f"{round_ratio:13.2f}")

    print(f"checked untimed, step by step, over each case's {WARMUP_S:g} s warm-up (no lock) "
          "and its longest measurement (no lock, actuator in contact; the ranges):")
    for case in cases:
        print(f"  {name(case)}: {longest[case]:,} steps, {check(case[1], case[0], longest[case])}")
    print("no case locked; the actuators were in contact throughout")
    for model in MODELS[1:]:
        case = PeriodCommands(model, "held")
        case.warm_up()
        case.advance(longest[("held", model)])
        settled = "yes" if case.settled() else "no (its settled shortcut not taken)"
        print(f"held command: the {model} actuator settled exactly by the end: {settled}")
    for command in COMMANDS:
        for model in MODELS[1:]:
            ratio = medians[(command, model)] / medians[(command, "ideal")]
            verdict = "meets" if ratio >= TARGET_RATIO else "MISSES"
            print(f"{model}, {command} command, {verdict} the {TARGET_RATIO} x ideal target: "
                  f"ratio {ratio:.3f}")


if __name__ == "__main__":
    main()
