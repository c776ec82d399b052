"""Review and re-simulation read a bag chunk by chunk: the same messages written by the mcap
library's own writer in another chunking, order, compression or without message indexes
give the same review and still re-simulate bit-identically; a bag without clutch_sim's
metadata (what `ros2 bag record` of our topics makes) is reviewed from the topics it has,
and re-simulation refuses it by name."""

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from clutch_sim.bag.layout import find_mcap_file
from support import CONFIG, TerminalRun, run_cli

SCENARIOS = {"breakaway": CONFIG / "scenarios" / "lock_and_breakaway.yaml",  # lock, unlock
             "fault": CONFIG / "scenarios" / "fault_cannot_unlock.yaml"}  # events, a fault
WINDOW_NS = 250_000_000


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def recorded(request, tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp(request.param) / "bag"
    result = run_cli("simulate", "--scenario", str(SCENARIOS[request.param]),
                     "--record", str(bag))
    assert result.returncode == 0, result.stderr
    return bag


def read_everything(bag: Path):
    """Schemas, channels, metadata and (channel id, log time, data) of every message."""
    with open(find_mcap_file(bag), "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        messages = [(channel.id, message.log_time, message.data)
                    for _, channel, message in reader.iter_messages(log_time_order=False)]
    return summary, metadata, messages


def rewrite(bag: Path, out_dir: Path, order, *, chunk_size: int, compression=CompressionType.LZ4,
            index_types=IndexType.ALL, keep_metadata=True, drop_topics=(),
            use_chunking=True) -> Path:
    """The bag's messages written again by the mcap library's writer, in `order(messages)`."""
    summary, metadata, messages = read_everything(bag)
    out_dir.mkdir()
    with open(out_dir / f"{out_dir.name}_0.mcap", "wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size, compression=compression,
                        index_types=index_types, use_chunking=use_chunking)
        writer.start(profile="ros2", library="test")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                      for sid, s in summary.schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                    schema_ids[c.schema_id], c.metadata)
                       for cid, c in summary.channels.items() if c.topic not in drop_topics}
        for channel_id, log_time, data in order(messages):
            if channel_id in channel_ids:
                writer.add_message(channel_ids[channel_id], log_time, data, log_time)
        for name, values in metadata if keep_metadata else ():
            writer.add_metadata(name, values)
        writer.finish()
    return out_dir


def topic_major_in_windows(messages):
    """Per 0.25 s of log time, each topic's messages together, the topics in reverse: every
    chunk overlaps its neighbours in time."""
    return sorted(messages, key=lambda m: (m[1] // WINDOW_NS, -m[0]))


def ties_reversed(messages):
    """Log-time order, the topics of each instant in reverse."""
    return sorted(messages, key=lambda m: (m[1], -m[0]))


def topic_major(messages):
    """Each topic's messages in one stretch: every chunk spans (almost) the whole run."""
    return sorted(messages, key=lambda m: m[0])


def review_json(bag: Path) -> dict:
    result = run_cli("review", "--json", str(bag))
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


REWRITES = {
    "topic-major windows, 16 KiB lz4 chunks": dict(order=topic_major_in_windows,
                                                   chunk_size=16 * 1024),
    "topic-major, 64 KiB zstd chunks": dict(order=topic_major, chunk_size=64 * 1024,
                                            compression=CompressionType.ZSTD),
    "ties reordered, uncompressed, no message indexes": dict(
        order=ties_reversed, chunk_size=4 * 1024, compression=CompressionType.NONE,
        index_types=IndexType.CHUNK | IndexType.METADATA),
}


@pytest.mark.parametrize("how", sorted(REWRITES))
def test_another_writers_chunking_and_order_give_the_same_review(recorded, tmp_path, how):
    other = rewrite(recorded, tmp_path / "other", **REWRITES[how])
    expected = review_json(recorded)
    assert expected["lock_times_s"], "the scenario should lock"
    assert review_json(other) == expected
    result = run_cli("resimulate", str(other))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "(bit-identical)" in result.stdout


def test_a_bag_without_clutch_sim_metadata_is_reviewed_from_its_topics(recorded, tmp_path):
    foreign = rewrite(recorded, tmp_path / "recorded_by_ros2_bag", topic_major_in_windows,
                      chunk_size=768 * 1024, keep_metadata=False,
                      drop_topics={"/clutch/power", "/clutch/shift_position"})
    expected = review_json(recorded)
    reviewed = review_json(foreign)
    assert reviewed["missing_topics"] == ["/clutch/power", "/clutch/shift_position"]
    for key in ("lock_times_s", "unlock_times_s", "fault_times_s", "fault_cleared_times_s",
                "duration_s", "peak_temperature_k", "final_base_speed_rad_s",
                "final_follower_speed_rad_s"):
        assert reviewed[key] == expected[key], key
    assert [e["start_s"] for e in reviewed["engagements"]] == [
        e["start_s"] for e in expected["engagements"]]
    text = run_cli("review", str(foreign))
    assert text.returncode == 0 and "not in the bag" in text.stdout
    assert "/clutch/power" in text.stdout

    refused = run_cli("resimulate", str(foreign))
    assert refused.returncode == 2
    assert "clutch_sim.parameters" in refused.stderr and "resimulate" in refused.stderr
    assert "Traceback" not in refused.stderr and len(refused.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["review", "resimulate"])
def test_a_bar_over_the_bags_seconds_on_a_terminal_and_none_with_quiet(recorded, command):
    run = TerminalRun(command, str(recorded))
    code, stdout = run.finish()
    assert code == 0 and stdout, run.shown
    assert f"{command} bag:" in run.shown and " s [" in run.shown, run.shown
    quiet = TerminalRun(command, str(recorded), "--quiet")
    code, stdout = quiet.finish()
    assert code == 0 and stdout and quiet.shown == ""
