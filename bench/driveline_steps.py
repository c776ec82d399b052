"""Internal model steps per second of the driveline plants against the single clutch.

Run: python bench/driveline_steps.py [--seconds 1.0] [--repeats 5]
Four cases, measured side by side in one run on one core, the repeats interleaved so machine
noise hits every case alike; prints the median of the repeats and its ratio to the single
clutch:
- the single clutch (ClutchPlant), set up as bench/model_steps.py's fixed case: base at
  150 rad/s, 20 N normal force. It slips at first and locks after about 55,000 steps (5.5 s
  simulated), so how much of a measurement slips depends on the machine's speed; a locked
  step costs less than a slipping one;
- the same plant as a two-shaft driveline, through make_plant's fast path
  (TwoShaftDriveline) and through the general solver (DrivelinePlant);
- a general driveline of 4 shafts, 3 clutches and a gear (FOUR_SHAFTS below) whose clutches
  lock and unlock over and over: the normal forces follow a 3-block cycle (blocks of 1000
  steps), low gear, direct drive, launch clutch open, with a constant engine torque; each
  clutch locks once and unlocks once a cycle, and a measurement runs whole cycles. The
  lock and unlock transitions are counted from sample() after every block (once per 1000
  steps, inside the timing) and printed, so the figure is shown to be measured while the
  clutches lock and unlock; a transition undone within its block is not counted.
Verdicts: the fast path keeps at least 90 % of the single clutch's steps/s (the issue
measures that 10 % against the previous commit's single clutch, which this run cannot
load: the ratio is printed as it is), and the 4-shaft case does at least 50,000 steps/s,
with what its ratio to the single clutch projects on a machine as fast as the one of
bench/README.md's figures. The projection assumes every case slows alike; where the single
clutch does under about 55,000 steps/s it never locks within a measurement, while in the
README's figure most of its steps were locked ones, about 1.2 x cheaper: the projection then
reads high by up to that factor.
"""

import argparse
import statistics
import time

from clutch_sim.config.parameters import validate
from clutch_sim.config.params_file import load_params
from clutch_sim.model.driveline import DrivelinePlant, TwoShaftDriveline, make_plant
from clutch_sim.model.plant import ClutchPlant, Inputs
from clutch_sim.run.headless import settle_heap

SINGLE = "single clutch (ClutchPlant)"
FAST = "two-shaft driveline (fast path)"
GENERAL = "two-shaft driveline (general solver)"
FOUR = "4 shafts, 3 clutches, locking and unlocking"
BLOCK_STEPS = 1000
MAX_FAST_PATH_LOSS = 0.10
TARGET_FOUR_SHAFT_STEPS_S = 50_000
# bench/README.md: model_steps.py's fixed case on 2026-12-13 (published in commit 3d86f12).
README_SINGLE_STEPS_S = 575_286
README_SINGLE_DATE = "2026-12-13"

TWO_SHAFTS = {
    "driveline.shafts": ["base", "follower"],
    "driveline.clutches": ["c"],
    "shafts.base.inertia": 0.1,
    "shafts.follower.inertia": 0.2,
    "shafts.base.initial_speed": 150.0,
    "clutches.c.base": "base",
    "clutches.c.follower": "follower",
}
TWO_SHAFT_INPUTS = (20.0, 0.0, 0.0, 0.0)  # c/normal_force, c/shift_force, base, follower

# engine -c1-> input; from input two paths to the output, DCT-like: c2 direct (1:1), c3
# through the lay shaft and gear g1 (lay = 2 x output). The output's damping is the load;
# the ambient conductance keeps the clutch temperatures bounded over any length of run.
# The initial state (c2 locked) is the one FOUR_SHAFT_CYCLE returns to at the end of each
# cycle, so a measurement runs the periodic regime from its first block.
FOUR_SHAFTS = {
    "driveline.shafts": ["engine", "input", "lay", "output"],
    "driveline.clutches": ["c1", "c2", "c3"],
    "driveline.gears": ["g1"],
    "shafts.engine.inertia": 0.2,
    "shafts.engine.damping": 0.01,
    "shafts.engine.initial_speed": 43.3,
    "shafts.input.inertia": 0.02,
    "shafts.input.initial_speed": 32.0,
    "shafts.lay.inertia": 0.02,
    "shafts.lay.initial_speed": 64.0,
    "shafts.output.inertia": 1.0,
    "shafts.output.damping": 0.5,
    "shafts.output.initial_speed": 32.0,
    "clutches.c1.base": "engine",
    "clutches.c1.follower": "input",
    "clutches.c2.base": "input",
    "clutches.c2.follower": "output",
    "clutches.c2.initial.locked": True,
    "clutches.c3.base": "input",
    "clutches.c3.follower": "lay",
    "gears.g1.base": "lay",
    "gears.g1.follower": "output",
    "gears.g1.ratio": 2.0,
    "thermal.ambient_conductance": 50.0,
}
ENGINE_TORQUE_NM = 20.0
LAUNCH_N, SHIFT_N = 1500.0, 800.0


def four_shaft_inputs(c1: float, c2: float, c3: float) -> tuple[float, ...]:
    """In command order: c1, c2, c3 (normal, shift force), engine, input, lay, output torque."""
    return (c1, 0.0, c2, 0.0, c3, 0.0, ENGINE_TORQUE_NM, 0.0, 0.0, 0.0)


# One input set per block, cycled: every clutch locks and unlocks once per cycle.
FOUR_SHAFT_CYCLE = (
    four_shaft_inputs(LAUNCH_N, 0.0, SHIFT_N),  # low gear: c3 locks, c2 lets go
    four_shaft_inputs(LAUNCH_N, SHIFT_N, 0.0),  # direct drive: c2 locks, c3 lets go
    four_shaft_inputs(0.0, SHIFT_N, 0.0),  # launch clutch open: c1 lets go, the engine revs
)

# A two-speed planetary (engine on the sun, the carrier driving the wheel through a halfshaft
# spring): low gear holds the ring by a freewheel to ground (f_low, one-way: the ring never
# turns backwards) or by the brake b_low; c_high locks sun and ring, direct drive, and the
# freewheel overruns by itself. The wheel's damping is the road load.
TRANSMISSION = {
    "driveline.shafts": ["sun", "ring", "carrier", "wheel"],
    "driveline.clutches": ["c_high", "b_low", "f_low"],
    "driveline.planetaries": ["p1"],
    "driveline.springs": ["halfshaft"],
    "shafts.sun.inertia": 0.2,
    "shafts.sun.damping": 0.01,
    "shafts.ring.inertia": 0.02,
    "shafts.carrier.inertia": 0.05,
    "shafts.wheel.inertia": 1.0,
    "shafts.wheel.damping": 0.5,
    "planetaries.p1.sun": "sun",
    "planetaries.p1.ring": "ring",
    "planetaries.p1.carrier": "carrier",
    "planetaries.p1.ratio": 1.5,
    "clutches.c_high.base": "sun",
    "clutches.c_high.follower": "ring",
    "clutches.b_low.base": "ground",
    "clutches.b_low.follower": "ring",
    "clutches.b_low.initial.locked": True,  # as the cycle ends: one cycle has every transition
    "clutches.f_low.base": "ground",
    "clutches.f_low.follower": "ring",
    "clutches.f_low.one_way": True,
    "springs.halfshaft.base": "carrier",
    "springs.halfshaft.follower": "wheel",
    "springs.halfshaft.stiffness": 2000.0,
    "springs.halfshaft.damping": 2.0,
    "thermal.ambient_conductance": 50.0,
}


def transmission_inputs(c_high: float, b_low: float, sun_nm: float) -> tuple[float, ...]:
    """In command order: c_high, b_low, f_low (normal, shift force), sun, ring, carrier,
    wheel torque."""
    return (c_high, 0.0, b_low, 0.0, 0.0, 0.0, sun_nm, 0.0, 0.0, 0.0)


# Every element locks and releases once per cycle: low gear on the freewheel; the upshift
# (c_high locks, the freewheel overruns); the coast in low with the brake holding the ring
# against the engine's drag torque (b_low locks, c_high lets go).
TRANSMISSION_CYCLE = (
    transmission_inputs(0.0, 0.0, ENGINE_TORQUE_NM),
    transmission_inputs(SHIFT_N, 0.0, ENGINE_TORQUE_NM),
    transmission_inputs(0.0, LAUNCH_N, -ENGINE_TORQUE_NM),
)


def timed_steps(plant, seconds: float, each_block=None, whole_blocks: int = 1) -> float:
    """Steps per second over at least `seconds`, in whole runs of `whole_blocks` blocks."""
    settle_heap()  # as the node and clutch-sim simulate do
    steps, start = 0, time.perf_counter()
    while (time.perf_counter() - start < seconds
           or steps % (whole_blocks * BLOCK_STEPS)):
        if each_block is not None:
            each_block(steps // BLOCK_STEPS)
        plant.advance(BLOCK_STEPS)
        steps += BLOCK_STEPS
    return steps / (time.perf_counter() - start)


def single_clutch(seconds: float) -> float:
    # As bench/model_steps.py's fixed case (shift force unused with a physical-signal linkage).
    plant = ClutchPlant(load_params("config/cone_clutch.yaml", {"initial.base_speed": 150.0}))
    plant.set_inputs(Inputs(normal_force_n=20.0))
    return timed_steps(plant, seconds)


def two_shaft(seconds: float, general: bool) -> float:
    params = validate(TWO_SHAFTS)
    plant = DrivelinePlant(params) if general else make_plant(params)
    if not general and not isinstance(plant, TwoShaftDriveline):
        raise SystemExit(f"make_plant gave {type(plant).__name__}, not the fast path")
    plant.set_inputs(TWO_SHAFT_INPUTS)
    return timed_steps(plant, seconds)


class Transitions:
    """Lock and unlock transitions of each clutch, from the samples after every block."""

    def __init__(self, clutch_count: int):
        self.locks = [0] * clutch_count
        self.unlocks = [0] * clutch_count
        self.blocks = 0

    def count(self, before: list[bool], after: list[bool]) -> None:
        for k, (was, now) in enumerate(zip(before, after, strict=True)):
            self.locks[k] += now and not was
            self.unlocks[k] += was and not now


def four_shafts(seconds: float, transitions: Transitions) -> float:
    # DrivelinePlant, not make_plant: steps_vs_commit.py runs this on earlier commits too.
    return cycled(DrivelinePlant(validate(FOUR_SHAFTS)), FOUR_SHAFT_CYCLE, seconds,
                  transitions)


def transmission(seconds: float, transitions: Transitions) -> float:
    return cycled(make_plant(validate(TRANSMISSION)), TRANSMISSION_CYCLE, seconds,
                  transitions)


def cycled(plant, cycle: tuple, seconds: float, transitions: Transitions) -> float:
    """Steps/s of `plant` with its inputs cycled a block each, counting its transitions."""
    locked = [clutch.locked for clutch in plant.sample().clutches]

    def each_block(block: int) -> None:
        nonlocal locked
        if block:  # the state the previous block ended in
            now = [clutch.locked for clutch in plant.sample().clutches]
            transitions.count(locked, now)
            locked = now
        transitions.blocks += 1
        plant.set_inputs(cycle[block % len(cycle)])

    rate = timed_steps(plant, seconds, each_block, len(cycle))
    transitions.count(locked, [clutch.locked for clutch in plant.sample().clutches])
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="per measurement")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    names = FOUR_SHAFTS["driveline.clutches"]
    transitions = Transitions(len(names))
    cases = {
        SINGLE: lambda: single_clutch(args.seconds),
        FAST: lambda: two_shaft(args.seconds, general=False),
        GENERAL: lambda: two_shaft(args.seconds, general=True),
        FOUR: lambda: four_shafts(args.seconds, transitions),
    }
    results = {name: [] for name in cases}
    for _ in range(args.repeats):  # interleaved, so machine noise hits every case alike
        for name, measure in cases.items():
            results[name].append(measure())
    medians = {name: statistics.median(values) for name, values in results.items()}
    single = medians[SINGLE]
    print(f"{'case':44} {'median steps/s':>15} {'vs single':>10}")
    for name, median in medians.items():
        print(f"{name:44} {median:15,.0f} {median / single:10.2f}")

    locks, unlocks = sum(transitions.locks), sum(transitions.unlocks)
    per_clutch = ", ".join(f"{name} {lock}/{unlock}" for name, lock, unlock in
                           zip(names, transitions.locks, transitions.unlocks, strict=True))
    moving = "" if all(transitions.locks) and all(transitions.unlocks) else (
        " (NOT every clutch locked and unlocked: the figure is not what the case claims)")
    print(f"4-shaft case: {locks} locks and {unlocks} unlocks (locks/unlocks: {per_clutch}) "
          f"in {transitions.blocks} blocks of {BLOCK_STEPS} steps over {args.repeats} "
          f"repeat(s){moving}")

    fast_ratio = medians[FAST] / single
    keeps = ("keeps its loss within" if fast_ratio >= 1.0 - MAX_FAST_PATH_LOSS
             else "LOSES more than")
    print(f"two-shaft fast path {keeps} {MAX_FAST_PATH_LOSS * 100:.0f} % vs the single clutch: "
          f"ratio {fast_ratio:.3f} to this tree's ClutchPlant (the issue's baseline is the "
          "previous commit's single clutch, not measured here)")
    four = medians[FOUR]
    four_ratio = four / single
    meets = "meets" if four >= TARGET_FOUR_SHAFT_STEPS_S else "MISSES"
    print(f"4 shafts, 3 clutches {meets} the {TARGET_FOUR_SHAFT_STEPS_S:,} steps/s target: "
          f"{four:,.0f} steps/s here, ratio {four_ratio:.3f} to the single clutch; projection "
          f"(not a measurement): {four_ratio * README_SINGLE_STEPS_S:,.0f} steps/s where the "
          f"single clutch does {README_SINGLE_STEPS_S:,} (bench/README.md, "
          f"{README_SINGLE_DATE})")


if __name__ == "__main__":
    main()
