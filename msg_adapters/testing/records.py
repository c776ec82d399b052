"""The state messages received so far, per topic, as CDR bytes with their publication
sequence numbers, and the periods every topic has.

Float64 and Bool carry no stamp. The node publishes each state topic once per published
period, from publishers it creates together at start, so the n-th publication of every topic
(its DDS publication sequence number n) belongs to period n: that number matches a period's
messages across topics, even if one was lost. An impaired run drops messages on purpose; it
publishes `~/impairments/dropped` every period, never dropped, naming the topics it dropped
(DropLog), so a topic that drops has published `n - (its drops in periods 1..n)` messages by
period n: its message of period n, or the last one before it where that period dropped it.
"""

from array import array

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from clutch_sim.sim_time import NS_PER_S


class TopicRecords:
    """One topic's messages: all of a node's messages on a topic have one length (its
    encoders write fixed layouts), so they are kept back to back in one buffer."""

    __slots__ = ("data", "last_seq", "record_size", "seqs")

    def __init__(self):
        self.data = bytearray()
        self.record_size = 0
        self.seqs = array("q")
        self.last_seq = 0  # the newest message's (0: none yet)

    def append(self, raw: bytes, seq: int) -> None:
        if not self.record_size:
            self.record_size = len(raw)
        elif len(raw) != self.record_size:
            raise ValueError(f"a message of {len(raw)} bytes where this topic's are "
                             f"{self.record_size}: not the node's fixed layout")
        self.data += raw
        self.seqs.append(seq)
        self.last_seq = seq

    def __len__(self) -> int:
        return len(self.seqs)

    def record(self, index: int) -> bytes:
        size = self.record_size
        return bytes(self.data[index * size:(index + 1) * size])

    def matrix(self, rows: np.ndarray) -> np.ndarray:
        """The records at indexes `rows`, one row of bytes each (a copy: a view would keep
        the buffer from growing)."""
        view = np.frombuffer(self.data, np.uint8).reshape(len(self.seqs), self.record_size)
        return view[rows]


class DropLog:
    """An impaired run's `~/impairments/dropped`, one message a period: its stamp and the
    topics (roles) it dropped; and for each topic that may drop (`droppable`: in lockstep
    those with a message link, else those dropping from the start) how many messages it had
    published by each period, for as long as no message of the log is missing (after a gap
    a drop might be unknown)."""

    __slots__ = ("droppable", "dropped", "last_seq", "published", "seqs", "stamps_ns")

    def __init__(self, droppable):
        self.droppable = frozenset(droppable)
        self.seqs = array("q")  # each message's period (publication sequence number)
        self.stamps_ns = array("q")
        self.dropped: list[frozenset[str]] = []
        self.published = {role: array("q") for role in self.droppable}  # by period 1, 2, ...
        self.last_seq = 0

    def append(self, raw: bytes, seq: int) -> None:
        message = deserialize_message(raw, DiagnosticArray)
        dropped = frozenset(status.name for status in message.status)
        if not dropped <= self.droppable:  # its earlier messages would be misplaced
            raise ValueError(f"~/impairments/dropped of period {seq} names "
                             f"{', '.join(sorted(dropped - self.droppable))}, which the "
                             "fixture did not count from the first period: it pairs the "
                             "periods of a drop_rate set live in lockstep mode only")
        if seq == 1 + self.known:  # no message missing before it: its counts are known
            for role, counts in self.published.items():
                counts.append((counts[-1] if counts else 0) + (role not in dropped))
        elif not self.seqs and self.droppable:
            raise ValueError(f"the first ~/impairments/dropped received is period {seq}'s: "
                             f"the periods of {', '.join(sorted(self.droppable))} (which drop "
                             "messages) cannot be paired without every one from the first")
        self.seqs.append(seq)
        self.stamps_ns.append(message.header.stamp.sec * NS_PER_S
                              + message.header.stamp.nanosec)
        self.dropped.append(dropped)
        self.last_seq = seq

    @property
    def known(self) -> int:
        """The periods 1..known whose published counts are known."""
        return len(next(iter(self.published.values()))) if self.published else self.last_seq

    def dropped_in(self, period: int) -> frozenset[str]:
        """The topics `period` dropped (none known if its message is missing)."""
        index = _index_of(self.seqs, period)
        return frozenset() if index is None else self.dropped[index]

    def published_by(self, role: str, period: int) -> int | None:
        """How many messages `role` had published by `period` (None if unknown)."""
        counts = self.published[role]
        return counts[period - 1] if 0 < period <= len(counts) else None

    def reached(self, role: str, seq: int) -> int:
        """The newest known period whose message on `role` (or the one before it, where the
        period dropped it) is its `seq`-th or earlier."""
        return int(np.searchsorted(np.frombuffer(self.published[role], np.int64), seq,
                                   side="right")) if self.published[role] else 0

    def period_of(self, role: str, seq: int) -> int:
        """The period that published `role`'s `seq`-th message (0 if not known)."""
        counts = np.frombuffer(self.published[role], np.int64) if self.published[role] else None
        if counts is None or counts[-1] < seq:
            return 0
        return int(np.searchsorted(counts, seq, side="left")) + 1


class Periods:
    """The periods received on every topic, by period number (its publication sequence
    number; an impaired run's messages of a dropping topic placed by `drops`)."""

    def __init__(self, topics: dict[str, TopicRecords], drops: DropLog | None = None):
        self.topics = topics
        self.drops = drops
        self._droppable = frozenset() if drops is None else drops.droppable

    def _seq(self, role: str, period: int) -> int | None:
        """The sequence number of `role`'s message of `period` (where the period dropped
        it: of the last one before it), None if unknown."""
        return self.drops.published_by(role, period) if role in self._droppable else period

    def last_seq(self) -> int:
        """The newest period every topic has reached (0 before any message)."""
        reached = [records.last_seq if role not in self._droppable
                   else self.drops.reached(role, records.last_seq)
                   for role, records in self.topics.items()]
        if self.drops is not None:
            reached.append(self.drops.last_seq)
        return min(reached)

    def first_seq(self) -> int:
        """The oldest period every topic has (0 before any message)."""
        if not all(records.seqs for records in self.topics.values()):
            return 0
        firsts = [records.seqs[0] if role not in self._droppable
                  else self.drops.period_of(role, records.seqs[0])
                  for role, records in self.topics.items()]
        return 0 if 0 in firsts else max(firsts)

    def indexes(self, period: int) -> dict[str, int] | None:
        """Index of `period`'s record in each topic, or None if a topic lacks it."""
        indexes = {}
        for name, records in self.topics.items():
            seq = self._seq(name, period)
            index = None if seq is None else _index_of(records.seqs, seq)
            if index is None:
                return None
            indexes[name] = index
        return indexes

    def latest(self) -> tuple[int, dict[str, int]] | None:
        """The newest complete period and its record's index in each topic, or None."""
        period, first = self.last_seq(), self.first_seq()
        while period >= first > 0:
            indexes = self.indexes(period)
            if indexes is not None:
                return period, indexes
            period -= 1  # a message of that period was lost: the one before
        return None

    def all(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Every complete period, in order, and its record's index in each topic."""
        first, last = self.first_seq(), self.last_seq()
        periods = np.arange(first, last + 1, dtype=np.int64) if first else np.empty(0, np.int64)
        complete = np.ones(len(periods), bool)
        found = {}
        for name, records in self.topics.items():
            seqs = np.frombuffer(records.seqs, np.int64) if records.seqs else np.zeros(1, np.int64)
            wanted = (periods if name not in self._droppable else
                      np.frombuffer(self.drops.published[name], np.int64)[periods - 1])
            index = np.minimum(np.searchsorted(seqs, wanted), len(seqs) - 1)
            complete &= seqs[index] == wanted
            found[name] = index
        return periods[complete], {name: index[complete] for name, index in found.items()}

    @staticmethod
    def missed(periods: np.ndarray) -> int:
        """Periods between the oldest and the newest of the complete `periods` (as `all`
        gives them) that are not complete: a message of theirs never arrived."""
        return int(periods[-1] - periods[0] + 1 - len(periods)) if len(periods) else 0


def _index_of(seqs: array, seq: int) -> int | None:
    """Where `seq` is in the ascending `seqs` (None if absent); the newest are checked
    first, since that is where a wanted period nearly always is."""
    last = len(seqs) - 1
    guess = last - (seqs[last] - seq) if last >= 0 else -1
    if 0 <= guess <= last and seqs[guess] == seq:  # no gap after it: direct
        return guess
    index = int(np.searchsorted(np.frombuffer(seqs, np.int64), seq)) if last >= 0 else 0
    return index if index <= last and seqs[index] == seq else None
