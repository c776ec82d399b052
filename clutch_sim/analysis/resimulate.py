"""Feeding a recording's inputs through a fresh plant and comparing every output."""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from clutch_sim.analysis.recorded_run import RecordedRun, TickBlock
from clutch_sim.config.parameters import ParameterError, Params
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.session import Session, TickObserver
from clutch_sim.run.signals import SIGNAL_NAMES, signal_names, signals
from clutch_sim.sim_time import to_ns


@dataclass
class Deviation:
    largest: float = 0.0  # absolute, in the signal's unit
    at_time_s: float = 0.0


@dataclass
class Comparison:
    """The largest deviation of every signal (clutch_sim.run.signals' names) of the plant."""

    names: tuple[str, ...] = SIGNAL_NAMES
    ticks: int = 0
    deviations: dict[str, Deviation] = field(default_factory=dict)

    def __post_init__(self):
        self.deviations = self.deviations or {name: Deviation() for name in self.names}

    @property
    def largest(self) -> float:
        return max(d.largest for d in self.deviations.values())

    def format(self) -> str:
        lines = [f"{'signal':22} {'largest deviation':>18}  at time"]
        for name, deviation in self.deviations.items():
            lines.append(f"{name:22} {deviation.largest:18.6g}  {deviation.at_time_s:.4f} s")
        return "\n".join(lines)


def applies_command_timeout(run: RecordedRun) -> bool:
    """A headless run feeds scenario inputs that never go stale; a node run timed out
    stale commands with sim.command_timeout."""
    return run.info.get("command_timeout", "applies") == "applies"


def resimulate(run: RecordedRun, params: Params | None = None, *observers: TickObserver,
               progress: Callable[[float], None] | None = None) -> Comparison:
    """Re-run the recorded commands and events, tick by tick at the recorded instants, with
    the recorded parameters (or `params`), comparing each output with the recorded one.
    Streamed: a block of the bag at a time. `progress(simulated_s)`."""
    params = params or run.params
    if params["sim.publish_rate"] != run.params["sim.publish_rate"]:
        raise ParameterError("sim.publish_rate", params["sim.publish_rate"],
                             f"must stay at the recorded {run.params['sim.publish_rate']:g} Hz "
                             "to re-simulate the recorded ticks")
    session = Session(params, command_timeout_s=None if applies_command_timeout(run) else 0.0)
    session.observers.extend(observers)
    period_ns = to_ns(session.period_s)
    comparison = Comparison(signal_names(params))
    driveline = params.driveline
    names = {} if driveline is None else {
        "shaft_names": [s.name for s in driveline.shafts],
        "clutch_names": [c.name for c in driveline.clutches],
        "spring_names": [s.name for s in driveline.springs]}
    # A triggered node applied each tick's commands before advancing to it.
    triggered = run.info.get("mode") == "triggered"
    previous_ns = None
    for block in run.blocks(progress):
        replayed = {name: np.empty(len(block)) for name in comparison.names}
        times_ns = block.time_ns.tolist()
        for index, time_ns in enumerate(times_ns):
            periods = 0 if previous_ns is None else round((time_ns - previous_ns) / period_ns)
            previous_ns = time_ns
            for event in block.events.get(index, ()):
                session.request(event)
            for topic, value in block.commands.get(index, ()):
                if topic == JOINT_COMMANDS_TOPIC:
                    session.receive_joint_commands(value)
                else:
                    session.receive(topic, value)
            tick = session.tick(periods, commands_first=triggered)
            values = signals(tick.sample, actuators=tick.actuators, **names)
            for name, series in replayed.items():
                series[index] = values[name]
        _compare(comparison, replayed, block)
    return comparison


def _compare(comparison: Comparison, replayed: dict[str, np.ndarray], block: TickBlock) -> None:
    """The block's recorded ticks (those with every state message) against the replay."""
    recorded = block.complete
    comparison.ticks += int(recorded.sum())
    if not recorded.any():
        return
    time_s = block.time_s[recorded]
    for name, deviation in comparison.deviations.items():
        difference = np.abs(replayed[name][recorded] - block.signals[name][recorded])
        difference[np.isnan(difference)] = np.inf  # NaN on one side only: a deviation
        worst = int(np.argmax(difference))
        if difference[worst] > deviation.largest:
            deviation.largest, deviation.at_time_s = float(difference[worst]), float(time_s[worst])
