"""BagWriter: round trip through rosbags and mcap_ros2, Jazzy metadata, directory handling,
and the MCAP structure as mcap's own reader checks it (summary, indexes, CRCs)."""

import io
import os
import struct
import zlib
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    MessageIndex,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import (
    CRCValidationError,
    StreamReader,
    breakup_chunk,
    get_chunk_data_stream,
)
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64, Header

from clutch_sim.bag import BagError, BagWriter, qos_profile
from clutch_sim.bag.bag_file import McapBagFile
from clutch_sim.bag.mcap_records import CHUNK_SIZE
from clutch_sim.bag.metadata import qos_profiles_yaml
from msg_adapters.messages.definitions import (
    DELIMITER_LINE,
    message_definition,
    type_description_hash,
)

START_NS = 1_700_000_000_123_456_789
STEP_NS = 1_000_000  # 1 ms of simulated time between messages
INFINITE = {"sec": 9223372036, "nsec": 854775807}
FLOAT64 = "std_msgs/msg/Float64"
TOPICS = {
    "/clutch/torque": ("std_msgs/msg/Float64", qos_profile()),
    "/clutch/locked": ("std_msgs/msg/Bool", qos_profile("reliable", "transient_local", 1)),
    "/clutch/joint_states": ("sensor_msgs/msg/JointState", qos_profile("best_effort", depth=5)),
    "/clutch/temperature": ("sensor_msgs/msg/Temperature", qos_profile()),
}


def stamp(time_ns):
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def make_message(topic, i, time_ns):
    """The i-th test message for ``topic``, stamped ``time_ns`` (nanoseconds)."""
    if topic == "/clutch/torque":
        return Float64(data=-12.5 + 0.25 * i)
    if topic == "/clutch/locked":
        return Bool(data=i % 2 == 1)
    header = Header(stamp=stamp(time_ns), frame_id=f"frame_{i}")
    if topic == "/clutch/joint_states":
        return JointState(
            header=header,
            name=["input_shaft", "output_shaft"],
            position=[0.1 * i, -0.2 * i],
            velocity=[10.0 + i, 9.5 + i],
            # Not empty: after an empty float64[] at the end, Fast-CDR pads 4 bytes, which
            # rosbags rejects (it allows at most 3 bytes of padding).
            effort=[0.5 * i],
        )
    return Temperature(header=header, temperature=80.0 + i / 8, variance=0.01)


def expected_messages(count=40):
    """(topic, log time ns, publish time ns, message) in write order, cycling over TOPICS."""
    topics = list(TOPICS)
    result = []
    for i in range(count):
        log_ns = START_NS + i * STEP_NS
        topic = topics[i % len(topics)]
        result.append((topic, log_ns, log_ns - 500, make_message(topic, i, log_ns)))
    return result


def write_bag(bag_dir, messages, **writer_options):
    """Write ``messages`` (as from expected_messages) to a new bag; return the writer."""
    with BagWriter(bag_dir, **writer_options) as writer:
        channels = {
            topic: writer.add_topic(
                topic,
                type_name,
                message_definition(type_name),
                [qos],
                type_description_hash(type_name),
            )
            for topic, (type_name, qos) in TOPICS.items()
        }
        writer.add_metadata("clutch_sim", {"scenario": "engage ramp", "seed": "7"})
        for topic, log_ns, publish_ns, message in messages:
            writer.write(channels[topic], serialize_message(message), log_ns, publish_ns)
    return writer


def assert_same_message(expected, actual, where="msg"):
    """Field by field (recursively) equality of an rclpy message and a decoded one."""
    for field in expected.get_fields_and_field_types():
        want, got = getattr(expected, field), getattr(actual, field)
        if hasattr(want, "get_fields_and_field_types"):
            assert_same_message(want, got, f"{where}.{field}")
        elif isinstance(want, (str, bool, int, float)):
            assert want == got, f"{where}.{field}"
        else:
            assert list(want) == list(got), f"{where}.{field}"


@pytest.fixture(scope="module")
def written_bag(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("bags") / "roundtrip"
    messages = expected_messages()
    write_bag(bag_dir, messages)
    return bag_dir, messages


def test_files_are_named_after_the_directory(written_bag):
    bag_dir, _ = written_bag
    assert sorted(os.listdir(bag_dir)) == ["metadata.yaml", "roundtrip_0.mcap"]


def test_rosbags_reads_every_message_field_by_field(written_bag):
    bag_dir, messages = written_bag
    with AnyReader([bag_dir]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            topic: type_name for topic, (type_name, _) in TOPICS.items()
        }
        read = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
        assert reader.message_count == len(messages)
        assert reader.start_time == START_NS
        assert reader.end_time == messages[-1][1] + 1  # rosbags reports end as last + 1 ns
    assert len(read) == len(messages)
    for (topic, log_ns, _, expected), (got_topic, got_ns, got) in zip(messages, read, strict=True):
        assert (got_topic, got_ns) == (topic, log_ns)
        assert_same_message(expected, got, topic)


def test_rosbags_sees_the_offered_qos(written_bag):
    bag_dir, _ = written_bag
    with AnyReader([bag_dir]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert qos["/clutch/locked"].durability == QosDurability.TRANSIENT_LOCAL
    assert qos["/clutch/locked"].depth == 1
    assert qos["/clutch/joint_states"].reliability == QosReliability.BEST_EFFORT
    assert qos["/clutch/torque"].reliability == QosReliability.RELIABLE


def test_mcap_ros2_decodes_every_message_field_by_field(written_bag):
    bag_dir, messages = written_bag
    with open(bag_dir / "roundtrip_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    assert len(decoded) == len(messages)
    for (topic, log_ns, publish_ns, expected), (schema, channel, record, got) in zip(
        messages, decoded, strict=True
    ):
        assert (channel.topic, schema.name) == (topic, TOPICS[topic][0])
        assert (record.log_time, record.publish_time) == (log_ns, publish_ns)
        assert_same_message(expected, got, topic)


def test_mcap_file_layout(written_bag):
    bag_dir, messages = written_bag
    with open(bag_dir / "roundtrip_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    assert header.library.startswith("clutch_sim/")
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert summary.statistics.message_count == len(messages)
    assert summary.statistics.message_start_time == START_NS
    assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}
    for channel in summary.channels.values():
        type_name, qos = TOPICS[channel.topic]
        assert channel.message_encoding == "cdr"
        assert channel.metadata == {
            "offered_qos_profiles": qos_profiles_yaml([qos]),
            "topic_type_hash": type_description_hash(type_name),
        }


def test_channel_qos_text_is_what_jazzy_writes():
    assert qos_profiles_yaml([qos_profile("best_effort", "transient_local", 3)]) == (
        "- history: keep_last\n  depth: 3\n  reliability: best_effort\n"
        "  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n"
        "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )


def test_mcap_metadata_records(written_bag):
    bag_dir, messages = written_bag
    with open(bag_dir / "roundtrip_0.mcap", "rb") as stream:
        records = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    assert records["clutch_sim"] == {"scenario": "engage ramp", "seed": "7"}
    rosbag2 = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert rosbag2["version"] == 9
    assert rosbag2["message_count"] == len(messages)


def test_metadata_yaml_has_the_jazzy_fields(written_bag):
    bag_dir, messages = written_bag
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    duration = messages[-1][1] - START_NS
    assert list(info) == [
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    ]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["duration"] == {"nanoseconds": duration}
    assert info["starting_time"] == {"nanoseconds_since_epoch": START_NS}
    assert info["message_count"] == len(messages)
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    assert info["relative_file_paths"] == ["roundtrip_0.mcap"]
    assert info["files"] == [
        {
            "path": "roundtrip_0.mcap",
            "starting_time": {"nanoseconds_since_epoch": START_NS},
            "duration": {"nanoseconds": duration},
            "message_count": len(messages),
        }
    ]
    assert info["custom_data"] is None
    assert info["ros_distro"] == "jazzy"
    per_topic = {topic: 0 for topic in TOPICS}
    for topic, *_ in messages:
        per_topic[topic] += 1
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        type_name, qos = TOPICS[meta["name"]]
        assert meta == {
            "name": meta["name"],
            "type": type_name,
            "serialization_format": "cdr",
            "offered_qos_profiles": [qos],
            "type_description_hash": type_description_hash(type_name),
        }
        assert entry["message_count"] == per_topic[meta["name"]]


def test_qos_profile_values():
    assert qos_profile() == {
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": INFINITE,
        "lifespan": INFINITE,
        "liveliness": "automatic",
        "liveliness_lease_duration": INFINITE,
        "avoid_ros_namespace_conventions": False,
    }
    with pytest.raises(ValueError, match="reliability"):
        qos_profile(reliability="sometimes")


def test_lz4_compression(tmp_path):
    write_bag(tmp_path / "lz4bag", expected_messages(8), compression="lz4")
    with AnyReader([tmp_path / "lz4bag"]) as reader:
        assert reader.message_count == 8
    with open(tmp_path / "lz4bag" / "lz4bag_0.mcap", "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert {c.compression for c in chunks} == {"lz4"}


def test_bag_without_messages(tmp_path):
    BagWriter(tmp_path / "empty").close()
    info = yaml.safe_load((tmp_path / "empty" / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    assert info["message_count"] == 0
    assert info["starting_time"] == {"nanoseconds_since_epoch": 2**63 - 1}
    assert info["duration"] == {"nanoseconds": 0}
    assert info["topics_with_message_count"] == []


def test_time_range_uses_min_and_max_log_time(tmp_path):
    messages = expected_messages(6)
    messages[2] = (messages[2][0], START_NS - 7, START_NS - 7, messages[2][3])
    write_bag(tmp_path / "unordered", messages)
    info = yaml.safe_load((tmp_path / "unordered" / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == START_NS - 7
    assert info["duration"]["nanoseconds"] == messages[-1][1] - (START_NS - 7)


def test_refuses_an_existing_directory(tmp_path):
    write_bag(tmp_path / "run", expected_messages(4))
    with pytest.raises(BagError, match="already exists; pass overwrite") as error:
        BagWriter(tmp_path / "run")
    assert str(tmp_path / "run") in str(error.value)


def test_overwrite_replaces_the_old_bag(tmp_path):
    write_bag(tmp_path / "run", expected_messages(12))
    write_bag(tmp_path / "run", expected_messages(4), overwrite=True)
    with AnyReader([tmp_path / "run"]) as reader:
        assert reader.message_count == 4


def test_overwrite_refuses_a_directory_that_is_not_a_bag(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("keep me")
    with pytest.raises(BagError, match="not bag files"):
        BagWriter(tmp_path / "notes", overwrite=True)
    assert (tmp_path / "notes" / "todo.txt").exists()


@pytest.mark.parametrize("parent", ["missing", "a_file"])
def test_bad_parent_directory_names_the_path(tmp_path, parent):
    (tmp_path / "a_file").write_text("")
    bag_dir = tmp_path / parent / "bag"
    with pytest.raises(BagError) as error:
        BagWriter(bag_dir)
    assert str(bag_dir) in str(error.value)


def unwritable_directory(tmp_path):
    """A directory in which this process cannot create entries."""
    if os.geteuid() == 0:
        return Path("/sys")  # root may write anywhere, but sysfs refuses new directories
    parent = tmp_path / "read_only"
    parent.mkdir(mode=0o500)
    return parent


def test_unwritable_parent_names_the_path(tmp_path):
    bag_dir = unwritable_directory(tmp_path) / "clutch_sim_test_bag"
    with pytest.raises(BagError, match="cannot create bag directory") as error:
        BagWriter(bag_dir)
    assert str(bag_dir) in str(error.value)


def test_misuse_is_reported(tmp_path):
    writer = BagWriter(tmp_path / "misuse")
    channel = writer.add_topic(
        "/a", "std_msgs/msg/Bool", message_definition("std_msgs/msg/Bool"), []
    )
    with pytest.raises(BagError, match="already added"):
        writer.add_topic("/a", "std_msgs/msg/Bool", "", [])
    with pytest.raises(BagError, match="pkg/msg/Name"):
        writer.add_topic("/b", "Bool", "", [])
    with pytest.raises(BagError, match="channel 99"):
        writer.write(99, b"", START_NS)
    with pytest.raises(BagError, match="log time -1"):
        writer.write(channel, b"", -1)
    with pytest.raises(BagError, match="str to str"):
        writer.add_metadata("bad", {"n": 1})
    writer.close()
    writer.close()  # idempotent
    with pytest.raises(BagError, match="is closed"):
        writer.write(channel, b"", START_NS)
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "other", compression="gzip")


def test_close_after_a_failed_write_keeps_the_flushed_data(tmp_path):
    writer = BagWriter(tmp_path / "broken")
    channel = writer.add_topic(
        "/x", "std_msgs/msg/Float64", message_definition("std_msgs/msg/Float64"), []
    )
    for i in range(5):
        writer.write(channel, serialize_message(Float64(data=float(i))), START_NS + i)
    writer.flush()
    writer.write(channel, serialize_message(Float64(data=5.0)), START_NS + 5)  # not flushed
    with pytest.raises(TypeError):
        writer.write(channel, "not bytes", START_NS + 6)  # fails inside the chunk builder
    with pytest.raises(BagError, match="failed or was interrupted"):
        writer.write(channel, serialize_message(Float64(data=7.0)), START_NS + 7)
    writer.close()
    with AnyReader([tmp_path / "broken"]) as reader:
        values = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert values == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert (tmp_path / "broken" / "broken_0.mcap.incomplete").exists()


def test_time_based_flush_puts_complete_chunks_on_disk(tmp_path):
    writer = BagWriter(tmp_path / "flushing", flush_interval_s=1e-6)
    channel = writer.add_topic(
        "/x", "std_msgs/msg/Float64", message_definition("std_msgs/msg/Float64"), []
    )
    for i in range(3):
        writer.write(channel, serialize_message(Float64(data=float(i))), START_NS + i)
    size_while_open = writer.mcap_path.stat().st_size
    writer.close()
    with open(writer.mcap_path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.chunk_count == 3
    last_chunk = summary.chunk_indexes[-1]
    assert size_while_open >= last_chunk.chunk_start_offset + last_chunk.chunk_length


def test_definition_text_includes_dependencies_once():
    text = message_definition("sensor_msgs/msg/JointState")
    assert text.startswith("# This is a message that holds data")
    assert text.count(f"\n{DELIMITER_LINE}\nMSG: std_msgs/Header\n") == 1
    assert text.count(f"\n{DELIMITER_LINE}\nMSG: builtin_interfaces/Time\n") == 1
    assert text.index("MSG: std_msgs/Header") < text.index("MSG: builtin_interfaces/Time")
    assert len(DELIMITER_LINE) == 80 and set(DELIMITER_LINE) == {"="}
    float64_msg = Path(get_package_share_directory("std_msgs"), "msg", "Float64.msg")
    assert message_definition("std_msgs/msg/Float64") == float64_msg.read_text()
    assert type_description_hash("std_msgs/msg/Float64").startswith("RIHS01_")


FOOTER_AND_MAGIC_SIZE = 1 + 8 + 20 + 8
"""Bytes of the Footer record (opcode, length, content) and the trailing magic."""
DATA_END_SIZE = 1 + 8 + 4
FOOTER_CRC_PREFIX_SIZE = 1 + 8 + 8 + 8
"""Bytes of the Footer record covered by its summary CRC: up to summary_offset_start."""
SUMMARY_GROUPS = {
    0x03: Schema,
    0x04: Channel,
    0x08: ChunkIndex,
    0x0B: Statistics,
    0x0D: MetadataIndex,
}
"""Opcode and record type of each group in the summary section."""


LARGE_BAG_PAYLOAD_SIZE = 132
MESSAGE_RECORD_PREFIX_SIZE = 1 + 8 + 2 + 4 + 8 + 8
"""Bytes of a Message record before its data: opcode, length, channel, sequence, times."""


def write_large_bag(bag_dir, count=24_000, compression="zstd"):
    """A closed bag of ``count`` 132-byte messages on two topics, several chunks long.

    Every 1000th message has a log time 5 ms before its predecessors, so log times are not
    sorted within a chunk. Returns [(topic, log time ns, publish time ns, data)] in write
    order.
    """
    written = []
    with BagWriter(bag_dir, compression=compression) as writer:
        channels = {
            topic: writer.add_topic(topic, FLOAT64, message_definition(FLOAT64), [qos_profile()])
            for topic in ("/a", "/b")
        }
        for i in range(count):
            topic = "/a" if i % 3 else "/b"
            log_ns = START_NS + i * STEP_NS - (5 * STEP_NS if i % 1000 == 999 else 0)
            data = b"\0\1\0\0" + i.to_bytes(8, "little") * 16
            assert len(data) == LARGE_BAG_PAYLOAD_SIZE
            writer.write(channels[topic], data, log_ns, log_ns + 7)
            written.append((topic, log_ns, log_ns + 7, data))
    return written


@pytest.fixture(scope="module")
def large_bag(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("bags") / "large"
    written = write_large_bag(bag_dir)
    return bag_dir / "large_0.mcap", written


def read_record_at(stream, offset):
    """The MCAP record that starts ``offset`` bytes into the file (chunks not broken up)."""
    stream.seek(offset)
    return next(StreamReader(stream, skip_magic=True, emit_chunks=True).records)


def test_mcap_indexed_read_equals_a_streaming_read(large_bag):
    mcap_path, written = large_bag
    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        in_file_order = list(reader.iter_messages(log_time_order=False))
        in_time_order = list(reader.iter_messages(log_time_order=True))
    with open(mcap_path, "rb") as stream:
        streamed = list(NonSeekingReader(stream).iter_messages(log_time_order=False))

    def key(item):
        _, channel, message = item
        return channel.topic, message.log_time, message.publish_time, message.data

    assert len(summary.chunk_indexes) == summary.statistics.chunk_count >= 3
    assert [key(m) for m in streamed] == written
    assert [key(m) for m in in_file_order] == written
    assert [key(m) for m in in_time_order] == sorted(written, key=lambda m: m[1])
    statistics = summary.statistics
    assert statistics.message_count == len(written)
    assert statistics.channel_message_counts == {1: 2 * len(written) // 3, 2: len(written) // 3}
    assert statistics.message_start_time == min(m[1] for m in written)
    assert statistics.message_end_time == max(m[1] for m in written)
    assert (statistics.schema_count, statistics.channel_count) == (1, 2)
    assert statistics.metadata_count == len(summary.metadata_indexes) == 1


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_other_compressions_over_several_chunks(tmp_path, compression):
    # Chunks are compressed block by block as messages arrive: every block must decode.
    written = write_large_bag(tmp_path / "bag", count=20_000, compression=compression)
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        chunk_indexes = reader.get_summary().chunk_indexes
        read = [(c.topic, m.log_time, m.publish_time, m.data)
                for _, c, m in reader.iter_messages(log_time_order=False)]
        for chunk_index in chunk_indexes:
            chunk = read_record_at(stream, chunk_index.chunk_start_offset)
            assert get_chunk_data_stream(chunk, validate_crc=True)[1] == chunk.uncompressed_size
    assert len(chunk_indexes) >= 3
    assert {c.compression for c in chunk_indexes} == {"" if compression == "none" else "lz4"}
    assert read == written
    with AnyReader([tmp_path / "bag"]) as any_reader:
        assert sorted(bytes(raw) for _, _, raw in any_reader.messages()) == sorted(
            data for *_, data in written)


def test_rosbags_reads_a_bag_of_several_chunks(large_bag):
    mcap_path, written = large_bag
    with AnyReader([mcap_path.parent]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        read = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert counts == {"/a": 2 * len(written) // 3, "/b": len(written) // 3}
    assert sorted(read) == sorted((topic, t, data) for topic, t, _, data in written)
    assert [t for _, t, _ in read] == sorted(t for _, t, _ in read)


def test_chunks_respect_the_size_limit_and_their_index(large_bag):
    mcap_path, _ = large_bag
    with open(mcap_path, "rb") as stream:
        summary = make_reader(stream).get_summary()
        for chunk_index in summary.chunk_indexes:
            # The message that makes a chunk reach its size limit finishes it.
            last_record_size = MESSAGE_RECORD_PREFIX_SIZE + LARGE_BAG_PAYLOAD_SIZE
            assert chunk_index.uncompressed_size < CHUNK_SIZE + last_record_size
            chunk = read_record_at(stream, chunk_index.chunk_start_offset)
            assert isinstance(chunk, Chunk)
            assert (chunk.message_start_time, chunk.message_end_time) == (
                chunk_index.message_start_time,
                chunk_index.message_end_time,
            )
            assert chunk.uncompressed_size == chunk_index.uncompressed_size
            assert len(chunk.data) == chunk_index.compressed_size
            _, size = get_chunk_data_stream(chunk, validate_crc=True)
            assert size == chunk.uncompressed_size
            messages = [r for r in breakup_chunk(chunk) if isinstance(r, Message)]
            assert chunk.message_start_time == min(m.log_time for m in messages)
            assert chunk.message_end_time == max(m.log_time for m in messages)


def test_message_indexes_point_at_every_message_of_their_chunk(large_bag):
    mcap_path, _ = large_bag
    with open(mcap_path, "rb") as stream:
        summary = make_reader(stream).get_summary()
        indexed = 0
        for chunk_index in summary.chunk_indexes:
            chunk = read_record_at(stream, chunk_index.chunk_start_offset)
            data_stream, size = get_chunk_data_stream(chunk)
            records = data_stream.read(size)
            message_count = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            index_end = chunk_index.chunk_start_offset + chunk_index.chunk_length
            assert min(chunk_index.message_index_offsets.values()) == index_end
            entries = 0
            for channel_id, offset in chunk_index.message_index_offsets.items():
                index = read_record_at(stream, offset)
                assert isinstance(index, MessageIndex) and index.channel_id == channel_id
                for log_time, record_offset in index.records:
                    opcode, _, record_channel, _, record_time = struct.unpack_from(
                        "<BQHIQ", records, record_offset
                    )
                    assert (opcode, record_channel, record_time) == (0x05, channel_id, log_time)
                entries += len(index.records)
            assert entries == message_count
            stream.seek(index_end + chunk_index.message_index_length)
            assert not isinstance(next(StreamReader(stream, skip_magic=True).records), MessageIndex)
            indexed += entries
    assert indexed == summary.statistics.message_count


def records_between(stream, start, end):
    """The MCAP records from file offset ``start`` up to ``end`` (bytes), which ends one."""
    stream.seek(start)
    records = StreamReader(stream, skip_magic=True, emit_chunks=True).records
    result = []
    while stream.tell() < end:
        result.append(next(records))
    assert stream.tell() == end
    return result


def test_summary_offsets_point_at_their_groups(written_bag):
    bag_dir, _ = written_bag
    with open(bag_dir / "roundtrip_0.mcap", "rb") as stream:
        footer_start = stream.seek(-FOOTER_AND_MAGIC_SIZE, io.SEEK_END)
        footer = read_record_at(stream, footer_start)
        offsets = records_between(stream, footer.summary_offset_start, footer_start)
        assert {o.group_opcode for o in offsets} == set(SUMMARY_GROUPS)
        assert all(isinstance(o, SummaryOffset) for o in offsets)
        assert offsets[0].group_start == footer.summary_start
        for offset in offsets:
            end = offset.group_start + offset.group_length
            records = records_between(stream, offset.group_start, end)
            assert records
            assert {type(r) for r in records} == {SUMMARY_GROUPS[offset.group_opcode]}


def test_crcs_are_written_and_mcap_validates_them(large_bag):
    mcap_path, written = large_bag
    data = mcap_path.read_bytes()
    with open(mcap_path, "rb") as stream:
        records = list(StreamReader(stream, validate_crcs=True, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and all(chunk.uncompressed_crc != 0 for chunk in chunks)
    data_end = next(r for r in records if isinstance(r, DataEnd))
    footer = records[-1]
    assert isinstance(footer, Footer)
    data_end_start = footer.summary_start - DATA_END_SIZE
    assert data_end.data_section_crc == zlib.crc32(data[:data_end_start])
    footer_start = len(data) - FOOTER_AND_MAGIC_SIZE
    crc_end = footer_start + FOOTER_CRC_PREFIX_SIZE
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : crc_end])
    with open(mcap_path, "rb") as stream:
        messages = list(StreamReader(stream, validate_crcs=True).records)
    assert sum(isinstance(r, Message) for r in messages) == len(written)


@pytest.mark.parametrize("where", ["chunk", "metadata"])
def test_mcap_detects_a_corrupt_byte_by_its_crc(tmp_path, where):
    write_bag(tmp_path / "crc", expected_messages(8), compression="none")
    mcap_path = tmp_path / "crc" / "crc_0.mcap"
    data = bytearray(mcap_path.read_bytes())
    # In the data of a message (caught by the chunk CRC) or of a metadata record outside
    # the chunks (caught only by the data section CRC).
    position = data.index(b"engage ramp") if where == "metadata" else data.index(b"frame_2")
    data[position] ^= 0x20
    mcap_path.write_bytes(data)
    with open(mcap_path, "rb") as stream:
        list(StreamReader(stream).records)  # without CRC checks, it reads
    with open(mcap_path, "rb") as stream, pytest.raises(CRCValidationError):
        list(StreamReader(stream, validate_crcs=True).records)


def test_uncompressed_chunks(tmp_path):
    messages = expected_messages(12)
    write_bag(tmp_path / "plain", messages, compression="none")
    with AnyReader([tmp_path / "plain"]) as reader:
        assert reader.message_count == 12
    with open(tmp_path / "plain" / "plain_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        chunks = reader.get_summary().chunk_indexes
        decoded = [m.decoded_message for m in reader.iter_decoded_messages()]
    assert {c.compression for c in chunks} == {""}
    for (topic, *_, expected), got in zip(messages, decoded, strict=True):
        assert_same_message(expected, got, topic)


def test_bag_file_summary_counts_the_open_chunk(tmp_path):
    bag_file = McapBagFile(tmp_path / "f.mcap", "zstd", file_name="f.mcap")
    channel = bag_file.add_topic("/x", FLOAT64, message_definition(FLOAT64), [])
    for i in range(3):
        bag_file.write(channel, b"\0\1\0\0" + bytes(8), START_NS + 10 - i, START_NS)
    bag_file.flush()
    bag_file.write(channel, b"\0\1\0\0" + bytes(8), START_NS + 20, START_NS)  # not flushed
    summary = bag_file.summary()
    assert (summary.file_name, summary.message_count) == ("f.mcap", 4)
    assert (summary.start_time_ns, summary.end_time_ns) == (START_NS + 8, START_NS + 20)
    assert bag_file.finish() == summary
