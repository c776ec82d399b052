"""The plant's exact states read back from an impaired run's bag (issue 25;
docs/recording_and_review.md, "Impaired runs").

The bag holds the state topics as published: an impaired field's value as a controller
received it, a delayed topic's message logged at the tick that sent it (holding the sample
of `delay_periods` periods before), nothing on a topic in a period it dropped. Review and
re-simulation work on the exact values, rebuilt per tick:

- an impaired field (value effects): its `truth/impairments/<name>` message of the tick;
- the other fields of a delayed topic: its message logged `delay_periods` periods later,
  unknown where none is (dropped, a tick of several periods, the end of the run) or where
  a ~/reset in between refilled the queue with a later sample;
- the other fields of a topic in a period it dropped: unknown.

A tick whose every state field is known is complete; the others keep their commands and
events (a tick at every period despite drops) but give no sample. What was published is
kept beside (PublishedStates), for re-simulation to compare bit for bit.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from clutch_sim.config.joints import shaft_joints
from clutch_sim.run.impairment_run import JOINT_FIELD_SIGNALS, RESET
from clutch_sim.run.impairment_topics import JOINT_STATES, TEMPERATURE_TOPIC
from clutch_sim.run.recording_names import IMPAIRMENT_TRUTH_PREFIX, IMPAIRMENTS_DROPPED, state_roles

_JOINT_FIELDS = {suffix: field for field, suffix in JOINT_FIELD_SIGNALS.items()}


@dataclass
class PublishedStates:
    """What an impaired run published at a block's ticks: per state role whether the tick
    has its message and its columns there (NaN where none; clutch_sim.bag.columns' names),
    the header stamps of its JointState and Temperature roles (ns, -1 where none), each
    impaired field's truth by impairment name (NaN where none), and the CDR bytes of the
    `impairments/dropped` message by tick index."""

    present: dict[str, np.ndarray]
    columns: dict[str, dict[str, np.ndarray]]
    stamps_ns: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    dropped: dict[int, bytes]


def published_field(params, signal: str) -> tuple[str, str]:
    """The state role and column (clutch_sim.bag.columns') that publish a signal
    (clutch_sim.run.signals' names; the single clutch's `base_effort`, as
    clutch_sim.run.impairment_run.topic_signals has it)."""
    joints = shaft_joints(params)
    if params.driveline is None:
        side, _, what = signal.partition("_")
        if side in ("base", "follower") and what in _JOINT_FIELDS:
            return JOINT_STATES, f"{_JOINT_FIELDS[what]}.{joints[side == 'follower']}"
    else:
        shaft, dot, what = signal.rpartition(".")
        if dot and shaft in joints:
            return JOINT_STATES, f"{_JOINT_FIELDS[what]}.{shaft}"
    owner, slash, name = signal.rpartition("/")
    if name == "temperature_c":
        return f"{owner}{slash}{TEMPERATURE_TOPIC}", "temperature"
    return signal, "data"


def impairment_column(item) -> str:
    """The column of an impaired field's topic that holds it."""
    if item.topic == JOINT_STATES:
        return f"{item.field}.{item.joint}"
    return "temperature" if item.topic.rpartition("/")[2] == TEMPERATURE_TOPIC else "data"


@dataclass
class _Pending:
    log_ticks: np.ndarray
    published: PublishedStates
    token: object  # the caller's, handed back with the block's exact columns


class ExactStates:
    """Rebuilds the exact state columns of an impaired run's ticks, batch by batch. A
    delayed topic's exact values come from later messages: `add` queues a batch, `ready`
    hands back (token, columns by role, complete) of each batch whose later messages have
    been read (every queued one with `final`)."""

    def __init__(self, params, names: dict[str, str], bag_topics, period_ns: float):
        roles = set(state_roles(params))
        # truth topic -> (impairment name, role, column)
        self.truth = {names[IMPAIRMENT_TRUTH_PREFIX + item.name]:
                      (item.name, item.topic, impairment_column(item))
                      for item in params.impairments.items if item.field and item.topic in roles}
        self._truth_only = {role for _, role, _ in self.truth.values() if role != JOINT_STATES}
        self.delays_ns = {item.topic: item.delay_periods * period_ns
                          for item in params.impairments.items
                          if item.topic in roles and item.delay_periods > 0}
        self._tolerance_ns = period_ns / 2  # a log time matches the nearest tick's
        dropped = names[IMPAIRMENTS_DROPPED]
        self.dropped_topic = dropped if dropped in bag_topics else ""
        self.topics = [topic for topic in self.truth if topic in bag_topics] + (
            [dropped] if self.dropped_topic else [])
        self._pending: deque[_Pending] = deque()
        # A delayed role's messages not yet needed by every queued batch: log times, columns.
        self._later: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {
            role: (np.zeros(0, np.int64), {}) for role in self.delays_ns}
        self._resets_ns = np.zeros(0, np.int64)  # log times of the ticks applying a ~/reset
        self._read_to_ns = -1

    def add(self, token, log_ticks: np.ndarray, published: PublishedStates,
            delayed_messages: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]],
            events: dict[int, list]) -> None:
        """Queue a batch: its ticks, what they published, every message of each delayed
        role in it (log times, columns) and the events by tick index."""
        self._pending.append(_Pending(log_ticks, published, token))
        for role, (times, columns) in delayed_messages.items():
            self._later[role] = _joined(self._later[role], (times, columns))
        resets = [int(log_ticks[tick]) for tick, applied in sorted(events.items())
                  if any(event.action == RESET for event in applied)]
        self._resets_ns = np.concatenate((self._resets_ns, np.array(resets, np.int64)))
        if len(log_ticks):
            self._read_to_ns = int(log_ticks[-1])

    def ready(self, final: bool = False):
        most_ns = max(self.delays_ns.values(), default=0.0)
        while self._pending and (final or not len(self._pending[0].log_ticks) or
                                 self._pending[0].log_ticks[-1] + most_ns <= self._read_to_ns):
            pending = self._pending.popleft()
            yield (pending.token, *self._exact(pending))

    def _exact(self, pending: _Pending) -> tuple[dict[str, dict[str, np.ndarray]], np.ndarray]:
        log_ticks, published = pending.log_ticks, pending.published
        columns = {role: dict(values) for role, values in published.columns.items()}
        known = {role: present.copy() for role, present in published.present.items()}
        for role, delay_ns in self.delays_ns.items():
            times, later = self._later[role]
            target_ns = log_ticks + delay_ns
            # The message of the tick nearest to t + delay (ticks are a period apart or more).
            index = np.minimum(np.searchsorted(times, target_ns - self._tolerance_ns),
                               max(len(times) - 1, 0))
            found = (times[index] <= target_ns + self._tolerance_ns) & (
                times[index] >= target_ns - self._tolerance_ns) if len(times) else np.zeros(
                len(log_ticks), bool)
            # A reset at a tick in (t, t + delay] restarted the queue with a later sample.
            found &= (np.searchsorted(self._resets_ns, target_ns + self._tolerance_ns, "right")
                      == np.searchsorted(self._resets_ns, log_ticks, "right"))
            columns[role] = {name: np.where(found, values[index], np.nan) if len(times)
                             else np.full(len(log_ticks), np.nan) for name, values in later.items()}
            known[role] = found
            if len(log_ticks) and len(times):  # what the next batches need stays
                keep = times > log_ticks[-1] + delay_ns
                self._later[role] = (times[keep], {n: v[keep] for n, v in later.items()})
        for role in self._truth_only:
            known[role] = np.ones(len(log_ticks), bool)
        for name, role, column in self.truth.values():
            exact = published.truth[name]
            columns.setdefault(role, {})[column] = exact
            known[role] = known.get(role, np.ones(len(log_ticks), bool)) & ~np.isnan(exact)
        complete = np.ones(len(log_ticks), bool)
        for values in known.values():
            complete &= values
        return columns, complete


def _joined(first: tuple[np.ndarray, dict], second: tuple[np.ndarray, dict]) -> tuple:
    """Two runs of one topic's messages (log times, columns) as one; a column one lacks is
    NaN there."""
    (times_a, columns_a), (times_b, columns_b) = first, second
    names = dict.fromkeys((*columns_a, *columns_b))
    return (np.concatenate((times_a, times_b)),
            {name: np.concatenate((columns_a.get(name, np.full(len(times_a), np.nan)),
                                   columns_b.get(name, np.full(len(times_b), np.nan))))
             for name in names})
