"""The state messages received so far, per topic, as CDR bytes with their publication
sequence numbers, and the periods every topic has.

Float64 and Bool carry no stamp. The node publishes each state topic exactly once per
published period, from publishers it creates together at start, so the n-th publication of
every topic (its DDS publication sequence number n) belongs to the same period: that number
matches a period's messages across topics, even if one was lost.
"""

from array import array

import numpy as np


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


class Periods:
    """The periods received on every topic, by publication sequence number."""

    def __init__(self, topics: dict[str, TopicRecords]):
        self.topics = topics

    def last_seq(self) -> int:
        """The newest sequence number every topic has reached (0 before any message)."""
        return min(records.last_seq for records in self.topics.values())

    def first_seq(self) -> int:
        """The oldest sequence number every topic has (0 before any message)."""
        if not all(records.seqs for records in self.topics.values()):
            return 0
        return max(records.seqs[0] for records in self.topics.values())

    def indexes(self, seq: int) -> dict[str, int] | None:
        """Index of period `seq`'s record in each topic, or None if a topic lacks it."""
        indexes = {}
        for name, records in self.topics.items():
            index = _index_of(records.seqs, seq)
            if index is None:
                return None
            indexes[name] = index
        return indexes

    def latest(self) -> dict[str, int] | None:
        """Index of the newest complete period's record in each topic, or None."""
        seq = self.last_seq()
        if seq and all(records.last_seq == seq for records in self.topics.values()):
            return {name: len(records) - 1 for name, records in self.topics.items()}
        first = self.first_seq()
        while seq >= first > 0:
            indexes = self.indexes(seq)
            if indexes is not None:
                return indexes
            seq -= 1  # a message of that period was lost: the one before
        return None

    def all(self) -> dict[str, np.ndarray]:
        """Record indexes of every complete period, in order, per topic."""
        seqs = {name: np.frombuffer(records.seqs, np.int64) if records.seqs
                else np.empty(0, np.int64) for name, records in self.topics.items()}
        common = None
        for values in seqs.values():
            common = values if common is None else np.intersect1d(common, values,
                                                                  assume_unique=True)
        return {name: np.searchsorted(values, common) for name, values in seqs.items()}

    def missed(self, rows: dict[str, np.ndarray]) -> int:
        """Periods between the oldest and the newest of the complete ones `rows` holds (as
        `all` gives them) that are not complete: a message of theirs never arrived."""
        name, indexes = next(iter(rows.items()))
        if not len(indexes):
            return 0
        seqs = self.topics[name].seqs
        return int(seqs[indexes[-1]] - seqs[indexes[0]] + 1 - len(indexes))


def _index_of(seqs: array, seq: int) -> int | None:
    """Where `seq` is in the ascending `seqs` (None if absent); the newest are checked
    first, since that is where a wanted period nearly always is."""
    last = len(seqs) - 1
    guess = last - (seqs[last] - seq) if last >= 0 else -1
    if 0 <= guess <= last and seqs[guess] == seq:  # no gap after it: direct
        return guess
    index = int(np.searchsorted(np.frombuffer(seqs, np.int64), seq)) if last >= 0 else 0
    return index if index <= last and seqs[index] == seq else None
