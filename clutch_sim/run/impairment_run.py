"""A run's impairments, period by period (issue 25): the state impairments on the values a
run publishes, and the command impairments on the commands it receives.

Every impairment draws its period's (normal, uniform) from its stream once per publish
period, t = 0 included, used or not (clutch_sim.run.impairment_streams), so a live change
or another impairment never shifts its values. The plant runs on exact values throughout:
only the published copy and the received commands are impaired.
"""

from dataclasses import dataclass, replace

from clutch_sim.config.impairments import Impairment
from clutch_sim.config.joints import shaft_joints
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.impairment_effects import CommandLink, MessageLink, ValueChain
from clutch_sim.run.impairment_streams import ImpairmentStream
from clutch_sim.run.impairment_topics import JOINT_STATES, TEMPERATURE_TOPIC
from clutch_sim.run.plant_state import CLUTCH_FIELDS, SINGLE_CLUTCH, PlantState, kelvin
from clutch_sim.run.session import Tick
from clutch_sim.run.signals import BOOL_TOPICS, signals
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
    """The state impairments of a run: each period, the published values of the signals
    they touch (by signal name, as clutch_sim.run.signals names them)."""

    def __init__(self, params):
        driveline = params.driveline
        self._names = {} if driveline is None else {
            "shaft_names": [s.name for s in driveline.shafts],
            "clutch_names": [c.name for c in driveline.clutches],
            "spring_names": [s.name for s in driveline.springs]}
        self._single_joints = None if driveline is not None else shaft_joints(params)
        commands = command_topic_names(params)
        items = [item for item in params.impairments.items if item.topic not in commands]
        self._streams = [ImpairmentStream(item.seed, item.name) for item in items]
        self._chains = [(k, signal_of(params, item), ValueChain(item))
                        for k, item in enumerate(items) if item.has_value_effects]
        self._links = [(k, item.topic, MessageLink(item), topic_signals(params, item.topic))
                       for k, item in enumerate(items) if item.has_message_effects]
        self._last_sent: dict[str, dict[str, float]] = {}
        self.dropped_topics: set[str] = set()  # the topics the last period dropped
        self.stamps_ns: dict[str, int] = {}  # the stamp each delayed topic published last
        self._period = 0
        # The signals with value effects, then every signal whose message is delayed or
        # dropped: those whose published value may differ from the exact one.
        self.value_signals = tuple(signal for _, signal, _ in self._chains)
        touched = list(self.value_signals)
        touched += [signal for *_, topic_signals_ in self._links for signal in topic_signals_]
        self.signals = tuple(dict.fromkeys(touched))
        # The signals of a topic that drops messages (a delay alone drops none).
        self.dropping_signals = frozenset(
            signal for _, _, link, topic_signals_ in self._links
            if link.impairment.drop_rate > 0.0 for signal in topic_signals_)

    def __bool__(self) -> bool:
        return bool(self._streams)

    def period(self, tick: Tick) -> dict[str, Published]:
        """The impaired signals of this tick's period."""
        if any(event.action == RESET for event in tick.events):
            self._reset(tick.time_s)
        exact = published_values(tick, self._names)
        draws = [stream.draw() for stream in self._streams]
        values = {signal: exact[signal] for signal in self.signals}
        for k, signal, chain in self._chains:
            values[signal] = chain.impair(self._period, tick.time_s, exact[signal], draws[k][0])
        dropped, self.dropped_topics = set(), set()
        stamp_ns = to_ns(tick.time_s)
        for k, topic, link, names in self._links:
            # A delayed message keeps its sample's stamp.
            message = {STAMP: stamp_ns, **{name: values[name] for name in names}}
            sent = link.send(message, draws[k][1])
            if sent is None:
                dropped.update(names)
                self.dropped_topics.add(topic)
                sent = self._last_sent.get(topic, message)
            self._last_sent[topic] = sent
            self.stamps_ns[topic] = sent[STAMP]
            values.update({name: sent[name] for name in names})
        self._period += 1
        return {signal: Published(values[signal], exact[signal], signal in dropped)
                for signal in self.signals}

    def truth(self, published: dict[str, Published]) -> dict[str, float]:
        """The exact value of each impaired field this period, by impairment name."""
        return {chain.impairment.name: published[signal].exact
                for _, signal, chain in self._chains}

    def _reset(self, time_s: float) -> None:
        for _, _, chain in self._chains:
            chain.reset(time_s)
        for _, topic, link, _ in self._links:
            link.reset()
            self._last_sent.pop(topic, None)
            self.stamps_ns.pop(topic, None)


def published_values(tick: Tick, names: dict) -> dict[str, float]:
    """Every published value of the tick by signal name, with the single clutch's joint
    efforts (its clutch torque on each shaft) as `base_effort` and `follower_effort`."""
    values = signals(tick.sample, actuators=tick.actuators, **names)
    if not isinstance(tick.sample, DrivelineSample):
        values["base_effort"] = -tick.sample.clutch_torque_nm
        values["follower_effort"] = tick.sample.clutch_torque_nm
    return values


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


def command_topic_names(params) -> set[str]:
    return set(command_defaults(params))


class CommandImpairments:
    """The command impairments of a run: each period every impaired command's value (the
    scenario's or a controller's, sent every period) goes through its value effects and its
    link, and what the link delivers is applied."""

    def __init__(self, params):
        commands = command_topic_names(params)
        self._items = [item for item in params.impairments.items if item.topic in commands]
        self._streams = [ImpairmentStream(item.seed, item.name) for item in self._items]
        self._chains = [ValueChain(item) if item.has_value_effects else None
                        for item in self._items]
        self._links = [CommandLink(item) for item in self._items]
        self.names = frozenset(item.topic for item in self._items)
        self._period = 0
        self.dropped: list[str] = []  # the impairments that dropped a command this period

    def __bool__(self) -> bool:
        return bool(self._items)

    def period(self, time_s: float, sent: dict[str, float]) -> list[tuple[str, float]]:
        """The (command, value) pairs to apply at this period, from the values `sent` now
        (by command name; every impaired command should have one each period)."""
        applied, self.dropped = [], []
        for item, stream, chain, link in zip(self._items, self._streams, self._chains,
                                             self._links, strict=True):
            normal, uniform = stream.draw()
            if item.topic in sent:
                value = sent[item.topic]
                if chain is not None:
                    value = chain.impair(self._period, time_s, value, normal)
                if link.receive(value, self._period, uniform):
                    self.dropped.append(item.name)
            applied += [(item.topic, value) for value in link.due(self._period)]
        self._period += 1
        return applied

    def reset(self, time_s: float) -> None:
        for chain, link in zip(self._chains, self._links, strict=True):
            if chain is not None:
                chain.reset(time_s)
            link.reset()


# A signal's field of the PlantState classes: a shaft's (a driveline's `<shaft>.<what>`,
# the single clutch's `base_<what>` and `follower_<what>`) and a spring's.
SHAFT_STATE_FIELDS = {"angle": "angle_rad", "speed": "speed_rad_s", "effort": "effort_nm"}
SPRING_STATE_FIELDS = {"torque": "torque_nm", "twist": "twist_rad"}
SINGLE_SHAFT_ROLES = ("base", "follower")


def as_received(state: PlantState, published: dict[str, Published], truth: dict[str, float],
                joint_states_stamp_ns: int | None = None) -> PlantState:
    """`state` with each impaired signal as published (a dropped message's: the last one
    published), the impairments' exact values under `truth`, by impairment name, and with a
    delayed joint_states its sample's stamp (a state's time is its joint_states')."""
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
    return replace(state, shafts=shafts, clutches=clutches, springs=springs, truth=truth)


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
                     if signal in impairments.value_signals or csv_column(signal) in columns}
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
