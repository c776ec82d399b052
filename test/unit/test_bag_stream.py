"""BagStream hands on every message in log-time order, ties in file order, whatever the
writer's chunking: the mcap library's own reader (log-time order) is the reference."""

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import clutch_sim.bag.stream
from clutch_sim.bag import BagError
from clutch_sim.bag.stream import BagStream


def write_bag(directory: Path, messages, *, chunk_size: int = 1 << 20, channels_of=None,
              use_chunking: bool = True) -> Path:
    """A bag directory of (topic, log time, data) messages in this file order; each topic
    on its own channel, or spread over `channels_of[topic]` channels in turn."""
    directory.mkdir()
    with open(directory / f"{directory.name}_0.mcap", "wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.LZ4,
                        use_chunking=use_chunking)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channels, turns = {}, {}
        for topic, log_time_ns, data in messages:
            if topic not in channels:
                count = (channels_of or {}).get(topic, 1)
                channels[topic] = [writer.register_channel(topic, "cdr", schema)
                                   for _ in range(count)]
                turns[topic] = 0
            channel = channels[topic][turns[topic] % len(channels[topic])]
            turns[topic] += 1
            writer.add_message(channel, log_time_ns, data, log_time_ns)
        writer.finish()
    return directory


def reference(bag: Path) -> list[tuple[str, int, bytes]]:
    with open(next(bag.glob("*_0.mcap")), "rb") as stream:
        return [(channel.topic, message.log_time, message.data) for _, channel, message
                in make_reader(stream).iter_messages(log_time_order=True)]


def test_ties_keep_the_file_order_when_chunks_are_not_in_time_order(tmp_path):
    # Two chunks: /a at 10 first in the file (its 200 bytes fill a 120-byte chunk), then /b
    # at 5 and at 10. Read in time order the second chunk comes first, yet at 10 /a was
    # written before /b.
    bag = write_bag(tmp_path / "bag", [("/a", 10, b"a" * 200), ("/b", 5, b"b5"),
                                       ("/b", 10, b"b10")], chunk_size=120)
    with open(next(bag.glob("*_0.mcap")), "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert [(c.message_start_time, c.message_end_time) for c in chunks] == [(10, 10), (5, 10)]
    assert list(BagStream(bag).raw_messages()) == reference(bag) == [
        ("/b", 5, b"b5"), ("/a", 10, b"a" * 200), ("/b", 10, b"b10")]


@pytest.mark.parametrize("chunk_size", [1, 200, 1 << 20])
def test_a_topic_on_two_channels_loses_nothing(tmp_path, chunk_size):
    messages = [(topic, t, f"{topic}{t}".encode()) for t in range(50) for topic in ("/x", "/y")]
    bag = write_bag(tmp_path / "bag", messages, chunk_size=chunk_size, channels_of={"/x": 2})
    stream = BagStream(bag)
    assert stream.message_counts == {"/x": 50, "/y": 50}
    assert list(stream.raw_messages()) == reference(bag)
    assert [t for _, t, _ in stream.raw_messages(["/x"])] == list(range(50))


@pytest.mark.parametrize("window_bytes", [64, 1000, 4 << 20])
def test_messages_outside_chunks_are_read_window_by_window(tmp_path, monkeypatch,
                                                          window_bytes):
    # Windows of 64 bytes end inside nearly every record: each is carried to the next.
    monkeypatch.setattr(clutch_sim.bag.stream, "WINDOW_BYTES", window_bytes)
    messages = [(topic, t // 2, f"{topic}{t}".encode() * (1 + t % 3))
                for t in range(200) for topic in ("/x", "/y")]
    bag = write_bag(tmp_path / "bag", messages, use_chunking=False)
    stream = BagStream(bag)
    assert list(stream.raw_messages()) == reference(bag)
    assert [t for _, t, _ in stream.raw_messages(["/y"], start_ns=50)] == [
        t // 2 for t in range(100, 200)]


def test_messages_outside_chunks_far_out_of_time_order_are_refused(tmp_path, monkeypatch):
    # Handed on 10 messages at a time: the late one comes after its time has been handed on.
    monkeypatch.setattr(clutch_sim.bag.stream, "WINDOW_BYTES", 64)
    monkeypatch.setattr(clutch_sim.bag.stream, "BATCH_MESSAGES", 10)
    messages = [("/x", t, b"x") for t in range(100, 200)] + [("/x", 5, b"late")]
    with pytest.raises(BagError, match="out of time order"):
        list(BagStream(write_bag(tmp_path / "bag", messages, use_chunking=False))
             .raw_messages())
