"""The fixture matches a period's messages across topics by DDS publication sequence number:
a message that never arrived drops its period's row instead of shifting another topic's
records into it, and the history says how many periods it lacks."""

import struct

from msg_adapters.testing.records import Periods, TopicRecords

TOPICS = ("joint_states", "slip", "locked")


def received(lost: dict[str, set[int]], periods: int) -> dict[str, TopicRecords]:
    """Each topic's records of periods 1..`periods` (a record holds its topic and period),
    less the `lost` periods of each topic."""
    topics = {name: TopicRecords() for name in TOPICS}
    for seq in range(1, periods + 1):
        for index, (name, records) in enumerate(topics.items()):
            if seq not in lost.get(name, set()):
                records.append(struct.pack("<qq", index, seq), seq)
    return topics


def periods_of_rows(topics: dict[str, TopicRecords], rows: dict) -> dict[str, list[int]]:
    """The period each row's record belongs to, per topic, read from the records."""
    return {name: [struct.unpack("<qq", topics[name].record(int(i)))[1] for i in rows[name]]
            for name in TOPICS}


def test_a_lost_message_drops_its_period_on_every_topic():
    topics = received({"slip": {3}, "locked": {5}}, periods=6)
    periods = Periods(topics)
    rows = periods.all()
    assert periods_of_rows(topics, rows) == dict.fromkeys(TOPICS, [1, 2, 4, 6])
    assert periods.missed(rows) == 2


def test_the_latest_period_is_the_newest_every_topic_has():
    topics = received({"locked": {6}}, periods=6)  # the last period's locked still on its way
    periods = Periods(topics)
    latest = periods.latest()
    assert {name: struct.unpack("<qq", topics[name].record(i))[1]
            for name, i in latest.items()} == dict.fromkeys(TOPICS, 5)
    assert periods.missed(periods.all()) == 0  # not missed: not yet complete


def test_nothing_missed_and_nothing_received():
    complete = Periods(received({}, periods=4))
    assert complete.missed(complete.all()) == 0
    empty = Periods({name: TopicRecords() for name in TOPICS})
    assert empty.missed(empty.all()) == 0 and empty.latest() is None
    assert all(len(rows) == 0 for rows in empty.all().values())
