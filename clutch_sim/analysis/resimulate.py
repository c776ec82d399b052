"""Feeding a recording's inputs through a fresh plant and comparing every output; for an
impaired run also what it published: the state impairments are re-applied (their streams
are deterministic) and each impaired signal's published value, each message link's drop
pattern and stamps and each impaired field's truth compared with the bag's, bit for bit."""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from clutch_sim.analysis.exact_states import published_field
from clutch_sim.analysis.recorded_run import RecordedRun, TickBlock
from clutch_sim.bag.columns import STAMPED_TYPES
from clutch_sim.config.impairments import is_impairment_name
from clutch_sim.config.parameters import ParameterError, Params
from clutch_sim.run.commands import command_impairment_items
from clutch_sim.run.impairment_run import StateImpairments
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.recording_names import IMPAIRMENTS_DROPPED
from clutch_sim.run.session import Session, Tick, TickObserver, has_state_impairments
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
        width = max(22, *map(len, self.deviations))
        lines = [f"{'signal':{width}} {'largest deviation':>18}  at time"]
        for name, deviation in self.deviations.items():
            lines.append(f"{name:{width}} {deviation.largest:18.6g}  "
                         f"{deviation.at_time_s:.4f} s")
        return "\n".join(lines)


def applies_command_timeout(run: RecordedRun) -> bool:
    """A headless run feeds scenario inputs that never go stale; a node run timed out
    stale commands with sim.command_timeout."""
    return run.info.get("command_timeout", "applies") == "applies"


class RecordedCommandLinks:
    """What the command impairments did in the recorded tick being re-simulated, as a run's
    CommandImpairments tells its own: `dropped` (the impairments whose links dropped a
    command), `stuck_now` (those whose command value stuck). Re-simulation applies the
    commands as recorded, after their links, so a bag of it repeats these as recorded."""

    def __init__(self):
        self.dropped: list[str] = []
        self.stuck_now: list[str] = []


def resimulate(run: RecordedRun, params: Params | None = None, *observers: TickObserver,
               progress: Callable[[float], None] | None = None,
               command_links: RecordedCommandLinks | None = None) -> Comparison:
    """Re-run the recorded commands and events, tick by tick at the recorded instants, with
    the recorded parameters (or `params`), comparing each output with the recorded one.
    Streamed: a block of the bag at a time. `progress(simulated_s)`; `command_links`, set
    to each tick's recorded command drops and stuck commands before the observers see it."""
    params = params or run.params
    if params["sim.publish_rate"] != run.params["sim.publish_rate"]:
        raise ParameterError("sim.publish_rate", params["sim.publish_rate"],
                             f"must stay at the recorded {run.params['sim.publish_rate']:g} Hz "
                             "to re-simulate the recorded ticks")
    session = Session(params, command_timeout_s=None if applies_command_timeout(run) else 0.0)
    # The state impairments' stuck sensors stick again by themselves; the commands' are
    # recorded as applied.
    command_impairments = {item.name for item in command_impairment_items(params)}
    session.observers.extend(observers)
    period_ns = to_ns(session.period_s)
    # What an impaired run published, where the recording has it to compare with.
    published = (_Published(run, params) if session.samples_every_period
                 and has_state_impairments(run.params) else None)
    comparison = Comparison((*signal_names(params), *(published.names if published else ())))
    driveline = params.driveline
    names = {} if driveline is None else {
        "shaft_names": [s.name for s in driveline.shafts],
        "clutch_names": [c.name for c in driveline.clutches],
        "spring_names": [s.name for s in driveline.springs]}
    # A triggered node applied each tick's commands before advancing to it.
    triggered = run.info.get("mode") == "triggered"
    previous_ns = None
    for block in run.blocks(progress):
        replayed = {name: np.empty(len(block)) for name in signal_names(params)}
        if published:
            published.start(len(block))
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
            if command_links is not None:
                command_links.dropped = block.dropped_commands.get(index, [])
                command_links.stuck_now = [name for name in block.sensors_stuck.get(index, ())
                                           if name in command_impairments]
            tick = session.tick(periods, commands_first=triggered)
            values = signals(tick.sample, actuators=tick.actuators, **names)
            for name, series in replayed.items():
                series[index] = values[name]
            if published:
                published.tick(index, tick, session.params)
        _compare(comparison, replayed, block)
        if published:
            published.compare(comparison, block)
    return comparison


def _compare(comparison: Comparison, replayed: dict[str, np.ndarray], block: TickBlock) -> None:
    """The block's recorded ticks (those with every state message) against the replay."""
    recorded = block.complete
    comparison.ticks += int(recorded.sum())
    if not recorded.any():
        return
    time_s = block.time_s[recorded]
    for name, series in replayed.items():
        _deviate(comparison, name, np.abs(series[recorded] - block.signals[name][recorded]),
                 time_s)


def _deviate(comparison: Comparison, name: str, difference: np.ndarray,
             time_s: np.ndarray) -> None:
    """Keep the largest of `difference` (NaN: a deviation) as `name`'s, if larger."""
    if not len(difference):
        return
    difference = np.where(np.isnan(difference), np.inf, difference)
    worst = int(np.argmax(difference))
    deviation = comparison.deviations[name]
    if difference[worst] > deviation.largest:
        deviation.largest, deviation.at_time_s = float(difference[worst]), float(time_s[worst])


class _Published:
    """An impaired run's published states, re-simulated: the state impairments applied to
    every period's sample (a tick of several periods' earlier ones first, as the node
    does) and compared with the bag's, block by block. A deviation's name is
    `<signal> published` (its value where both published), `<topic> dropped` (inf where one
    dropped and the other did not),
    `impairments/dropped` (inf where its statuses name other topics than were dropped),
    `<topic> stamp` (s, a JointState or Temperature message link's) and `<impairment>
    truth`."""

    def __init__(self, run: RecordedRun, params: Params):
        self._run = run
        self.impairments = impairments = StateImpairments(params)
        self._fields = {signal: published_field(params, signal) for signal in impairments.signals}
        self._stamped = [topic for topic in impairments.link_topics
                         if run.stream.topics.get(run.topic_names[topic]) in STAMPED_TYPES]
        self._truths = [chain.impairment.name for chain in impairments.chains]
        self.names = (*(f"{signal} published" for signal in impairments.signals),
                      *(f"{topic} dropped" for topic in impairments.link_topics),
                      IMPAIRMENTS_DROPPED,
                      *(f"{topic} stamp" for topic in self._stamped),
                      *(f"{name} truth" for name in self._truths))

    def start(self, ticks: int) -> None:
        impairments = self.impairments
        self._values = {signal: np.empty(ticks) for signal in impairments.signals}
        self._dropped = {topic: np.zeros(ticks, bool) for topic in impairments.link_topics}
        self._dropped_sets: list[set[str]] = []
        self._stamps_ns = {topic: np.zeros(ticks, np.int64) for topic in self._stamped}
        self._truth = np.empty((ticks, len(self._truths)))

    def tick(self, index: int, tick: Tick, params: Params) -> None:
        impairments = self.impairments
        if any(event.action == "parameters" and any(map(is_impairment_name, event.changes))
               for event in tick.events):
            impairments.update(params.impairments)  # the node's from the tick applying it
        for earlier in tick.earlier_periods:
            impairments.period(earlier)
        for signal, sent in impairments.period(tick).items():
            self._values[signal][index] = sent.value
        for topic in impairments.dropped_topics:
            self._dropped[topic][index] = True
        self._dropped_sets.append(set(impairments.dropped_topics))
        for topic, stamps_ns in self._stamps_ns.items():
            stamps_ns[index] = impairments.stamps_ns[topic]
        self._truth[index] = impairments.exact

    def compare(self, comparison: Comparison, block: TickBlock) -> None:
        recorded, time_s = block.published, block.time_s
        missing = np.full(len(block), np.nan)  # what the bag lacks deviates
        for topic, dropped in self._dropped.items():
            _deviate(comparison, f"{topic} dropped",
                     np.where(dropped != recorded.present[topic], 0.0, np.inf), time_s)
        for signal, values in self._values.items():
            role, column = self._fields[signal]
            dropped = self._dropped.get(role)  # a topic without a link drops nothing
            both = recorded.present[role] if dropped is None else recorded.present[role] & ~dropped
            bag = recorded.columns[role].get(column, missing)
            _deviate(comparison, f"{signal} published", np.abs(values - bag)[both], time_s[both])
        statuses = self._statuses(recorded.dropped, len(block))
        _deviate(comparison, IMPAIRMENTS_DROPPED,
                 np.array([0.0 if sent == bag else np.inf
                           for sent, bag in zip(self._dropped_sets, statuses, strict=True)]),
                 time_s)
        for topic, stamps_ns in self._stamps_ns.items():
            bag_ns = recorded.stamps_ns.get(topic, -1) - self._run.time_offset_ns
            here = recorded.present[topic]
            _deviate(comparison, f"{topic} stamp",
                     np.abs(stamps_ns - bag_ns)[here] * 1e-9, time_s[here])
        for k, name in enumerate(self._truths):
            _deviate(comparison, f"{name} truth",
                     np.abs(self._truth[:, k] - recorded.truth.get(name, missing)), time_s)

    def _statuses(self, messages: dict[int, bytes], ticks: int) -> list[set[str] | None]:
        """The topics each tick's `impairments/dropped` names (None: no such message)."""
        topic = self._run.topic_names[IMPAIRMENTS_DROPPED]
        return [{status.name for status in self._run.stream.decode(topic, messages[i]).status}
                if i in messages else None for i in range(ticks)]
