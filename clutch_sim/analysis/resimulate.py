"""Feeding a recording's inputs through a fresh plant and comparing every output."""

from dataclasses import dataclass, field

from clutch_sim.analysis.recorded_run import RecordedRun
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


def resimulate(run: RecordedRun, params: Params | None = None,
               *observers: TickObserver) -> Comparison:
    """Re-run the recorded commands and events, tick by tick at the recorded instants, with
    the recorded parameters (or `params`), comparing each output with the recorded one."""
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
    names = (((), ()) if driveline is None else ([s.name for s in driveline.shafts],
                                                 [c.name for c in driveline.clutches]))
    # A triggered node applied each tick's commands before advancing to it.
    triggered = run.info.get("mode") == "triggered"
    previous_ns = None
    for recorded in run.ticks:
        periods = 0 if previous_ns is None else round((recorded.time_ns - previous_ns) / period_ns)
        previous_ns = recorded.time_ns
        for event in recorded.events:
            session.request(event)
        for topic, value in recorded.commands:
            if topic == JOINT_COMMANDS_TOPIC:
                session.receive_joint_commands(value)
            else:
                session.receive(topic, value)
        tick = session.tick(periods, commands_first=triggered)
        if recorded.signals:
            _compare(comparison, signals(tick.sample, *names, tick.actuators),
                     recorded.signals, tick.time_s)
    return comparison


def _compare(comparison: Comparison, replayed: dict, recorded: dict, time_s: float) -> None:
    comparison.ticks += 1
    for name, deviation in comparison.deviations.items():
        difference = abs(replayed[name] - recorded[name])
        if not difference <= deviation.largest:  # also catches NaN
            deviation.largest, deviation.at_time_s = difference, time_s
