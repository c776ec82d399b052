"""A run's impairments, period by period (issue 25): the state impairments on the values a
run publishes, and the command impairments on the commands it receives.

Every impairment draws its period's (normal, uniform) from its stream once per publish
period, t = 0 included, used or not (clutch_sim.run.impairment_streams), so a live change
or another impairment never shifts its values. The plant runs on exact values throughout:
only the published copy and the received commands are impaired.
"""

import math
from dataclasses import dataclass, replace
from functools import partial
from operator import attrgetter

from clutch_sim.config.impairments import Impairment
from clutch_sim.config.joints import shaft_joints
from clutch_sim.run.commands import command_impairment_items, state_impairment_items
from clutch_sim.run.impairment_effects import CommandLink, MessageLink, ValueChain
from clutch_sim.run.impairment_streams import ImpairmentStream
from clutch_sim.run.impairment_topics import JOINT_STATES, TEMPERATURE_TOPIC
from clutch_sim.run.joint_commands import JointCommands
from clutch_sim.run.plant_state import CLUTCH_FIELDS, SINGLE_CLUTCH, PlantState, kelvin
from clutch_sim.run.session import Tick
from clutch_sim.run.signals import (
    ACTUATOR_SIGNALS,
    BOOL_TOPICS,
    FLOAT_TOPICS,
    SPRING_TOPICS,
    temperature_c,
)
from clutch_sim.sim_time import to_ns, to_s

# A JointState field -> the signal suffix of a shaft's value (signals(): `<shaft>.speed`).
JOINT_FIELD_SIGNALS = {"position": "angle", "velocity": "speed", "effort": "effort"}
RESET = "reset"
STAMP = "stamp"  # a queued message's stamp, beside its signals


@dataclass(frozen=True)
class Published:
    """One impaired signal of a period: the value published, the exact one, and whether
    its message was dropped (the value is then the last one published)."""

    value: float
    exact: float
    dropped: bool = False


class StateImpairments:
    """The state impairments of a run, period by period (by signal name, as
    clutch_sim.run.signals names them).

    Each period `impair(tick)` gives the value chains' impaired values of the period
    (`chains` order; the exact ones in `exact`), then `send()` puts each linked topic's
    message through its link (whatever the caller queues, a dict of values or a message's
    bytes: what it publishes, or nothing where it drops).
    `period(tick)` does both on the signals' values, for the CSV and a headless controller;
    the node does both on its encoded messages (msg_adapters.messages.impaired_states)."""

    def __init__(self, params):
        items = state_impairment_items(params)
        self._streams = [ImpairmentStream(item.seed, item.name) for item in items]
        streams = dict(zip(items, self._streams, strict=True))
        self.chains = [ValueChain(item) for item in items if item.has_value_effects]
        self.chain_signals = tuple(signal_of(params, chain.impairment) for chain in self.chains)
        # Each chain with its stream and the reader of its exact value.
        self._chain_plan = [(chain, streams[chain.impairment], signal_reader(params, signal))
                            for chain, signal in zip(self.chains, self.chain_signals,
                                                     strict=True)]
        self.links = [MessageLink(item) for item in items if item.has_message_effects]
        self.link_topics = tuple(link.impairment.topic for link in self.links)
        self._link_plan = [(link.impairment.topic, link, streams[link.impairment])
                           for link in self.links]
        self._link_signals = [topic_signals(params, topic) for topic in self.link_topics]
        linked = [signal for names in self._link_signals for signal in names]
        # The linked signals' readers (a chain's exact value is read by `impair`).
        self._link_readers = {signal: signal_reader(params, signal) for signal in linked
                              if signal not in self.chain_signals}
        self.exact: list[float] = []  # each chain's exact value this period
        self.stuck_now: list[str] = []  # the impairments whose sensor stuck this period
        self._stuck_chains = self._chains_with_stuck_at()
        self._last_sent: dict[str, dict[str, float]] = {}
        self.dropped_topics: set[str] = set()  # the topics the last period dropped
        self.stamps_ns: dict[str, int] = {}  # the stamp each delayed topic published last
        self._period = -1  # the current period's index (0 at t = 0)
        # The signals with value effects, then every signal whose message is delayed or
        # dropped: those whose published value may differ from the exact one.
        self.signals = tuple(dict.fromkeys((*self.chain_signals, *linked)))
        # The signals of a topic that drops messages (a delay alone drops none).
        self.dropping_signals = frozenset(
            signal for link, names in zip(self.links, self._link_signals, strict=True)
            if link.impairment.drop_rate > 0.0 for signal in names)

    def __bool__(self) -> bool:
        return bool(self._streams)

    def impair(self, tick: Tick) -> list[float]:
        """Draw the period's numbers and give each value chain's impaired value of the
        tick's sample (a ~/reset among the tick's events first resets chains and links)."""
        if tick.events and any(event.action == RESET for event in tick.events):
            # At the plant's reset: before the advance of a triggered tick.
            self.reset(tick.time_s if tick.applied_s is None else tick.applied_s)
        time_s = tick.time_s
        self._period = period = self._period + 1
        self.exact = exact = []
        values = []
        for chain, stream, read in self._chain_plan:
            value = read(tick)
            exact.append(value)
            # The normal only where it is used (the period's draws are its own regardless).
            normal = stream.normal(period) if chain.impairment.noise_std else 0.0
            values.append(chain.impair(period, time_s, value, normal))
        if self._stuck_chains or self.stuck_now:
            self.stuck_now = [chain.impairment.name for chain in self._stuck_chains
                              if chain.stuck_period == period]
        return values

    def send(self, messages: dict) -> list[MessageLink]:
        """This period's message links on `messages` (topic -> the period's message of each
        linked topic, at least; after `impair`), in place: a topic keeps what its link
        publishes (the message or a delayed one) or is removed where the link drops its
        slot. Gives the links that dropped."""
        period, dropped = self._period, []
        for topic, link, stream in self._link_plan:
            sent = link.send(messages[topic], stream, period)
            if sent is None:
                del messages[topic]
                dropped.append(link)
            else:
                messages[topic] = sent
        return dropped

    def period(self, tick: Tick) -> dict[str, Published]:
        """The impaired signals of this tick's period, as values."""
        exact = {signal: read(tick) for signal, read in self._link_readers.items()}
        values = dict(exact)
        values.update(zip(self.chain_signals, self.impair(tick), strict=True))
        exact.update(zip(self.chain_signals, self.exact, strict=True))
        stamp_ns = to_ns(tick.time_s)
        # A delayed message keeps its sample's stamp.
        messages = {topic: {STAMP: stamp_ns, **{name: values[name] for name in names}}
                    for topic, names in zip(self.link_topics, self._link_signals, strict=True)}
        unsent = dict(messages)
        self.send(messages)
        dropped, self.dropped_topics = set(), set()
        for topic, names in zip(self.link_topics, self._link_signals, strict=True):
            sent = messages.get(topic)
            if sent is None:
                dropped.update(names)
                self.dropped_topics.add(topic)
                sent = self._last_sent.get(topic, unsent[topic])
            self._last_sent[topic] = sent
            self.stamps_ns[topic] = sent[STAMP]
            values.update({name: sent[name] for name in names})
        return {signal: Published(values[signal], exact[signal], signal in dropped)
                for signal in self.signals}

    def truth(self, published: dict[str, Published]) -> dict[str, float]:
        """The exact value of each impaired field this period, by impairment name."""
        return {chain.impairment.name: published[signal].exact
                for chain, signal in zip(self.chains, self.chain_signals, strict=True)}

    def update(self, impairments) -> None:
        """New live settings (Params.impairments after a parameter change)."""
        by_name = {item.name: item for item in impairments.items}
        for effect in (*self.chains, *self.links):
            effect.update(by_name[effect.impairment.name])
        self._stuck_chains = self._chains_with_stuck_at()

    def _chains_with_stuck_at(self) -> list[ValueChain]:
        """The chains whose sensor can stick (the others need no look each period)."""
        return [chain for chain in self.chains if chain.impairment.stuck_at_s is not None]

    def reset(self, time_s: float) -> None:
        """~/reset at simulated time `time_s` (ValueChain.reset, MessageLink.reset)."""
        for chain in self.chains:
            chain.reset(time_s)
        for topic, link in zip(self.link_topics, self.links, strict=True):
            link.reset()
            self._last_sent.pop(topic, None)
            self.stamps_ns.pop(topic, None)


def signal_reader(params, signal: str):
    """A function of a Tick -> the exact value of one signal of it, as
    clutch_sim.run.signals.signals() gives it, and the single clutch's joint efforts (its
    clutch torque on each shaft) as `base_effort` and `follower_effort`: one signal read
    alone, every period (a plain field through operator.attrgetter, no Python call)."""
    owner, slash, name = signal.rpartition("/")
    driveline = params.driveline
    if not slash:
        if driveline is None:
            role, _, what = name.partition("_")
            if what == "effort":
                sign = -1.0 if role == "base" else 1.0
                return lambda tick: sign * tick.sample.clutch_torque_nm
            if what in ("angle", "speed"):
                return attrgetter(f"sample.{role}_{SHAFT_STATE_FIELDS[what]}")
        else:
            shaft, _, what = signal.rpartition(".")
            index = [s.name for s in driveline.shafts].index(shaft)
            field = SHAFT_STATE_FIELDS[what]
            return lambda tick: getattr(tick.sample.shafts[index], field)
    springs = [] if driveline is None else [s.name for s in driveline.springs]
    if owner in springs:
        index, field = springs.index(owner), SPRING_TOPICS[name]
        return lambda tick: getattr(tick.sample.springs[index], field)
    clutch = 0 if driveline is None else [c.name for c in driveline.clutches].index(owner)
    if name in ACTUATOR_SIGNALS:
        field = ACTUATOR_SIGNALS[name]
        return lambda tick: getattr(tick.actuators[clutch], field)
    clutch_of = (attrgetter("sample") if driveline is None
                 else lambda tick: tick.sample.clutches[clutch])
    if name == "temperature_c":
        return lambda tick: temperature_c(clutch_of(tick))
    if name in BOOL_TOPICS:
        field = BOOL_TOPICS[name]
        return lambda tick: float(getattr(clutch_of(tick), field))
    field = FLOAT_TOPICS[name]
    if driveline is None:
        return attrgetter(f"sample.{field}")
    return lambda tick: getattr(clutch_of(tick), field)


def signal_of(params, item: Impairment) -> str:
    """The signal name (signals()') of an impairment's field."""
    if item.topic == JOINT_STATES:
        suffix = JOINT_FIELD_SIGNALS[item.field]
        if params.driveline is not None:
            return f"{item.joint}.{suffix}"
        role = "base" if item.joint == shaft_joints(params)[0] else "follower"
        return f"{role}_{suffix}"
    owner, slash, topic = item.topic.rpartition("/")
    if topic == TEMPERATURE_TOPIC:
        return f"{owner}{slash}temperature_c"
    return item.topic


def topic_signals(params, topic: str) -> tuple[str, ...]:
    """The signals a topic's message carries (a JointState's: each shaft's angle, speed and
    effort)."""
    if topic == JOINT_STATES:
        if params.driveline is not None:
            return tuple(f"{shaft.name}.{suffix}" for shaft in params.driveline.shafts
                         for suffix in JOINT_FIELD_SIGNALS.values())
        return tuple(f"{role}_{suffix}" for role in ("base", "follower")
                     for suffix in JOINT_FIELD_SIGNALS.values())
    owner, slash, name = topic.rpartition("/")
    return (f"{owner}{slash}temperature_c" if name == TEMPERATURE_TOPIC else topic,)


class CommandImpairments:
    """The command impairments of a run: the commands received in a period on an impaired
    topic (the node's, as they arrive; headless, the scenario's or a controller's value,
    sent every period) go through the value effects of the topic's impairments, in `names`
    order, each with its period's normal, then through their links, each with its uniform
    (at most one of them delays or drops: check_impairments; the others pass a command on
    in the same period); what the last link delivers is applied. A command is a Float64's
    value or joint_commands' JointCommands, whose impaired field is one joint's effort or
    position."""

    def __init__(self, params):
        items = command_impairment_items(params)
        streams = {item.name: ImpairmentStream(item.seed, item.name) for item in items}
        # Every impairment has a link, so that a drop_rate set live drops on any of them.
        self.links = [CommandLink(item) for item in items]
        self.names = frozenset(item.topic for item in items)
        # By topic, in `names` order: (topic, its value chains with their streams, its
        # links with theirs).
        self._topics = [
            (topic,
             [(ValueChain(item), streams[item.name]) for item in items
              if item.topic == topic and item.has_value_effects],
             [(link, streams[link.impairment.name]) for link in self.links
              if link.impairment.topic == topic])
            for topic in dict.fromkeys(item.topic for item in items)]
        self._arrived: dict[str, list] = {topic: [] for topic in self.names}
        self._period = 0
        self.dropped: list[str] = []  # the impairments that dropped a command last period
        self.stuck_now: list[str] = []  # those whose command stuck last period (stuck_at)

    def __bool__(self) -> bool:
        return bool(self.links)

    def receive(self, topic: str, command) -> None:
        """A command of an impaired topic (a Float64's value, joint_commands'
        JointCommands), received in the current period."""
        self._arrived[topic].append(command)

    def period(self, time_s: float) -> list[tuple[str, object]]:
        """End the current period (at simulated time `time_s`): the (topic, command) pairs
        its links deliver now, in the order received. Every command received in one period
        has that period's draws: one message a period, as a controller sends, is judged
        alone."""
        applied, self.dropped, self.stuck_now = [], [], []
        period = self._period
        for topic, chains, links in self._topics:
            commands, self._arrived[topic] = self._arrived[topic], []
            for chain, stream in chains if commands else ():
                impair = partial(_impaired_command, chain, period, time_s,
                                 stream.normal(period))
                commands = [with_field_impaired(command, chain.impairment, impair)
                            for command in commands]
                if chain.stuck_period == period:
                    self.stuck_now.append(chain.impairment.name)
            for link, stream in links:
                for command in commands:
                    if link.receive(command, stream, period):
                        self.dropped.append(link.impairment.name)
                commands = link.due(period)
            applied += [(topic, command) for command in commands]
        self._period = period + 1
        return applied

    def update(self, impairments) -> None:
        """New live settings (Params.impairments after a parameter change)."""
        by_name = {item.name: item for item in impairments.items}
        for _, chains, links in self._topics:
            for effect in (*(chain for chain, _ in chains), *(link for link, _ in links)):
                effect.update(by_name[effect.impairment.name])

    def reset(self, time_s: float) -> None:
        """~/reset: the commands waiting in the links are discarded (those received since
        the last period too)."""
        for arrived in self._arrived.values():
            arrived.clear()
        for _, chains, links in self._topics:
            for chain, _ in chains:
                chain.reset(time_s)
            for link, _ in links:
                link.reset()


def _impaired_command(chain: ValueChain, period: int, time_s: float, normal: float,
                      value: float) -> float:
    """A command's value through its value effects; a non-finite one passes as it is (their
    finite fallback is for published values): the plant rejects and counts it."""
    return chain.impair(period, time_s, value, normal) if math.isfinite(value) else value


def with_field_impaired(command, item: Impairment, impair):
    """A command with the field `item` impairs changed by `impair`: a Float64's value, or in
    joint_commands' JointCommands the effort or position of `item.joint` (unchanged where
    the message commands none)."""
    if not isinstance(command, JointCommands):
        return impair(command)
    field = "efforts" if item.field == "effort" else "positions"
    pairs = tuple((joint, impair(value) if joint == item.joint else value)
                  for joint, value in getattr(command, field))
    return replace(command, **{field: pairs})


# A signal's field of the PlantState classes: a shaft's (a driveline's `<shaft>.<what>`,
# the single clutch's `base_<what>` and `follower_<what>`) and a spring's.
SHAFT_STATE_FIELDS = {"angle": "angle_rad", "speed": "speed_rad_s", "effort": "effort_nm"}
SPRING_STATE_FIELDS = {"torque": "torque_nm", "twist": "twist_rad"}
SINGLE_SHAFT_ROLES = ("base", "follower")


def as_received(state: PlantState, published: dict[str, Published], truth: dict[str, float],
                joint_states_stamp_ns: int | None = None,
                dropped: frozenset[str] = frozenset()) -> PlantState:
    """`state` with each impaired signal as published (a dropped message's: the last one
    published, its topic in `dropped`), the impairments' exact values under `truth`, by
    impairment name, and with a delayed joint_states its sample's stamp (a state's time is
    its joint_states')."""
    if joint_states_stamp_ns is not None:
        state = replace(state, time_s=to_s(joint_states_stamp_ns),
                        stamp_ns=joint_states_stamp_ns)
    shafts, clutches, springs = dict(state.shafts), dict(state.clutches), dict(state.springs)
    shaft_names = list(state.shafts)
    for signal, sent in published.items():
        owner, slash, topic = signal.rpartition("/")
        if slash and owner in springs:
            springs[owner] = replace(springs[owner], **{SPRING_STATE_FIELDS[topic]: sent.value})
            continue
        shaft, what = _shaft_signal(signal, shaft_names)
        if shaft is not None:
            shafts[shaft] = replace(shafts[shaft], **{SHAFT_STATE_FIELDS[what]: sent.value})
            continue
        clutch = owner if slash else SINGLE_CLUTCH
        field, value = _clutch_field(topic, sent.value)
        clutches[clutch] = replace(clutches[clutch], **{field: value})
    return replace(state, shafts=shafts, clutches=clutches, springs=springs, truth=truth,
                   dropped=dropped)


def _shaft_signal(signal: str, shaft_names: list[str]) -> tuple[str | None, str]:
    """(the shaft, angle/speed/effort) of a joint_states signal, (None, '') for another."""
    shaft, dot, what = signal.rpartition(".")
    if dot and shaft in shaft_names:
        return shaft, what
    role, underscore, what = signal.partition("_")
    if underscore and role in SINGLE_SHAFT_ROLES and what in SHAFT_STATE_FIELDS:
        return shaft_names[SINGLE_SHAFT_ROLES.index(role)], what
    return None, ""


def _clutch_field(topic: str, value: float) -> tuple[str, object]:
    """The ClutchState field of a clutch topic's signal and the value as it holds it."""
    if topic == "temperature_c":
        return "temperature_k", kelvin(value)
    field = CLUTCH_FIELDS[topic]
    return field, bool(value) if topic in BOOL_TOPICS else value


# A signal's state topic name -> its CSV column's name where they differ.
CSV_NAMES = {"temperature_c": "temperature", "applied_normal_force": "normal_force"}
TRUTH_SUFFIX = ".truth"
DROPPED_SUFFIX = ".dropped"


def csv_column(signal: str) -> str:
    """The CSV column of a signal: `base_speed`, `temperature` (the CSV's kelvin),
    a driveline's `engine.speed`, `c1.clutch_torque`, `c1.normal_force`, `halfshaft.torque`."""
    owner, slash, topic = signal.rpartition("/")
    column = CSV_NAMES.get(topic, topic)
    return f"{owner}.{column}" if slash else column


class ImpairedCsv:
    """The CSV of an impaired run: each impaired column holds the value as published, its
    exact value follows as `<column>.truth`, and on a topic that drops messages
    `<column>.dropped` (1 where the period's message was dropped: the value is then the last
    one published). A field without a column gets one, after the others."""

    def __init__(self, columns: tuple[str, ...], impairments: StateImpairments):
        by_column = {csv_column(signal): signal for signal in impairments.signals
                     if signal in impairments.chain_signals or csv_column(signal) in columns}
        self._dropping = impairments.dropping_signals
        self._plan: list[tuple[str, object]] = []  # (what, column index or signal)
        header = []
        for index, column in enumerate(columns):
            header.append(column)
            signal = by_column.get(column)
            if signal is None:
                self._plan.append(("exact", index))
                continue
            self._plan += [("published", signal), ("exact", index)]
            header.append(column + TRUTH_SUFFIX)
            if signal in self._dropping:
                self._plan.append(("dropped", signal))
                header.append(column + DROPPED_SUFFIX)
        for column, signal in by_column.items():
            if column not in columns:
                self._plan += [("published", signal), ("truth", signal)]
                header += [column, column + TRUTH_SUFFIX]
                if signal in self._dropping:
                    self._plan.append(("dropped", signal))
                    header.append(column + DROPPED_SUFFIX)
        self.header = tuple(header)

    def row(self, exact_cells: list[str], published: dict[str, Published]) -> list[str]:
        cells = []
        for what, key in self._plan:
            if what == "exact":
                cells.append(exact_cells[key])
            elif what == "published":
                cells.append(_cell(key, published[key].value))
            elif what == "truth":
                cells.append(_cell(key, published[key].exact))
            else:
                cells.append("1" if published[key].dropped else "0")
        return cells


def _cell(signal: str, value: float) -> str:
    """A published value as the CSV writes its column: temperatures in kelvin, booleans 0/1."""
    if signal.rpartition("/")[2] == "temperature_c":
        return repr(kelvin(value))
    if signal.rpartition("/")[2] in BOOL_TOPICS:
        return repr(int(value))
    return repr(value)
