"""The fixture matches a period's messages across topics by DDS publication sequence number:
a message that never arrived drops its period's row instead of shifting another topic's
records into it, and the history says how many periods it lacks. An impaired run's drops
are placed by `~/impairments/dropped`: a period whose message a topic dropped shows that
topic's last one before it."""

import struct

import pytest

from msg_adapters.messages import cdr
from msg_adapters.testing.records import DropLog, Periods, TopicRecords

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
    complete, rows = periods.all()
    assert list(complete) == [1, 2, 4, 6]
    assert periods_of_rows(topics, rows) == dict.fromkeys(TOPICS, [1, 2, 4, 6])
    assert periods.missed(complete) == 2


def test_the_latest_period_is_the_newest_every_topic_has():
    topics = received({"locked": {6}}, periods=6)  # the last period's locked still on its way
    periods = Periods(topics)
    period, latest = periods.latest()
    assert period == 5 and {name: struct.unpack("<qq", topics[name].record(i))[1]
                            for name, i in latest.items()} == dict.fromkeys(TOPICS, 5)
    assert periods.missed(periods.all()[0]) == 0  # not missed: not yet complete


def test_nothing_missed_and_nothing_received():
    complete = Periods(received({}, periods=4))
    assert complete.missed(complete.all()[0]) == 0
    empty = Periods({name: TopicRecords() for name in TOPICS})
    assert empty.missed(empty.all()[0]) == 0 and empty.latest() is None
    assert all(len(rows) == 0 for rows in empty.all()[1].values())


def impaired(dropped: dict[int, set[str]], periods: int, lost_log=(), first_log: int = 1):
    """The records of an impaired run's periods 1..`periods`, each topic's message holding
    its period, less those `dropped` names per period; and its drop log (less the periods
    `lost_log`, from `first_log` on)."""
    topics = {name: TopicRecords() for name in TOPICS}
    drops = DropLog(droppable=("slip", "joint_states"))
    published = dict.fromkeys(TOPICS, 0)
    for period in range(1, periods + 1):
        for index, (name, records) in enumerate(topics.items()):
            if name not in dropped.get(period, set()):
                published[name] += 1
                records.append(struct.pack("<qq", index, period), published[name])
        if period >= first_log and period not in lost_log:
            statuses = [(1, name, "dropped", "link") for name in sorted(dropped.get(period, ()))]
            drops.append(cdr.encode_diagnostic_array(0, period * 1_000_000, statuses), period)
    return topics, drops


def test_a_dropped_message_shows_the_topics_last_one_and_shifts_no_later_period():
    # slip dropped in periods 2 and 3, joint_states (the stamped one) in 3 and 5.
    topics, drops = impaired({2: {"slip"}, 3: {"slip", "joint_states"}, 5: {"joint_states"}},
                             periods=6)
    periods = Periods(topics, drops)
    complete, rows = periods.all()
    assert list(complete) == [1, 2, 3, 4, 5, 6] and periods.missed(complete) == 0
    assert periods_of_rows(topics, rows) == {"joint_states": [1, 2, 2, 4, 4, 6],
                                             "slip": [1, 1, 1, 4, 5, 6],
                                             "locked": [1, 2, 3, 4, 5, 6]}
    assert periods.latest()[0] == 6 and periods.indexes(3) == {
        name: list(rows[name])[2] for name in TOPICS}
    assert list(drops.stamps_ns) == [k * 1_000_000 for k in range(1, 7)]
    assert drops.dropped[2] == {"slip", "joint_states"} and not drops.dropped[0]


def test_a_period_waits_for_its_drop_log_and_a_lost_one_ends_the_dropping_topics_pairing():
    topics, drops = impaired({2: {"slip"}}, periods=5, lost_log={4})
    periods = Periods(topics, drops)
    # Period 4's drops are unknown: slip's message of 4 and later cannot be placed.
    assert periods.last_seq() == 3 and list(periods.all()[0]) == [1, 2, 3]
    assert periods.indexes(5) is None


def test_a_drop_log_received_from_a_later_period_on_is_refused():
    with pytest.raises(ValueError, match="the first ~/impairments/dropped received is period "
                                         "3's: the periods of joint_states, slip"):
        impaired({}, periods=4, first_log=3)


def test_a_drop_of_a_topic_the_log_does_not_count_is_refused():
    drops = DropLog(droppable=("slip",))
    with pytest.raises(ValueError, match="~/impairments/dropped of period 1 names locked, which "
                                         "the fixture did not count from the first period"):
        drops.append(cdr.encode_diagnostic_array(0, 1_000_000, [(1, "locked", "dropped", "l")]),
                     1)
