"""Cost of BagWriter.write per message, in microseconds, for small CDR payloads.

Run: python bench/bag_write.py [--messages 50000] [--repeats 5] [--compression zstd]
                               [--content state|noise] [--replay BAG_DIR]
Each measurement writes ``--messages`` messages into a fresh bag with the default flush
interval, and times the writes plus the final ``flush()`` (so every chunk is compressed and
on disk). Not timed: building the messages, and ``close()`` (summary and metadata.yaml, once
per bag). Prints the median over the repeats for 12- and 120-byte payloads, and for the
messages of a recorded bag if ``--replay`` names one (e.g. from ``clutch-sim simulate
--record``; they are repeated, later in time, up to ``--messages``).
Budget: about 0.7 us per message (the bag layer gets about 15 ms per 10,000 messages).
Also the same messages written the way the node records, one ``write_batch`` of
TICK_MESSAGES messages per tick: their cost per message, and the longest single batch, chunk
finishing included, which a real-time loop has to fit into the idle part of a period.

Synthetic payloads cycle over four topics and are CDR: the encapsulation header, then
float64 values that differ in every message. ``state`` (default) is like a recorded clutch
state: a 12-byte payload is one varying value (std_msgs/Float64); in longer payloads at most
6 values vary and the rest stay constant, as names and parameters do in a JointState.
``noise`` varies every value, the worst case for the compressor.
"""

import argparse
import itertools
import math
import statistics
import struct
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from clutch_sim.bag import BagWriter, qos_profile

PAYLOAD_SIZES = (12, 120)
"""Synthetic payload sizes measured, in bytes."""
TOPICS = ("/clutch/torque", "/clutch/speed", "/clutch/locked", "/clutch/joint_states")
FLOAT64 = ("std_msgs/msg/Float64", "float64 data\n")
"""Type name and schema text of the synthetic topics."""
START_NS = 1_700_000_000_000_000_000
STEP_NS = 100_000
"""Log time step between synthetic messages, in nanoseconds: 10,000 per simulated second."""
TARGET_US = 0.7
TICK_MESSAGES = 14
"""Messages the node records per tick (states and commands)."""
CDR_HEADER = b"\0\1\0\0"
"""CDR encapsulation header: little-endian plain CDR."""
STATE_VARYING_VALUES = 6
"""Values that vary per message in a ``state`` payload."""

Topics = dict[str, tuple[str, str]]
"""Topic name -> (type name, schema text)."""
Messages = list[tuple[str, bytes, int]]
"""(topic, CDR bytes, log time in nanoseconds) in write order."""


def cdr_payload(i: int, size: int, content: str) -> bytes:
    """The synthetic payload (``size`` bytes, at least 12) of the ``i``-th message."""
    count = (size - len(CDR_HEADER)) // 8
    varying = count if content == "noise" else min(count, STATE_VARYING_VALUES)
    values = [100.0 * math.sin(i * 1e-4 * (k + 1)) for k in range(varying)]
    values += [0.5 * k for k in range(count - varying)]
    return (CDR_HEADER + struct.pack(f"<{count}d", *values)).ljust(size, b"\0")


def synthetic_messages(payload_size: int, count: int, content: str) -> tuple[Topics, Messages]:
    """``count`` messages of ``payload_size`` bytes, cycling over TOPICS."""
    messages = [
        (TOPICS[i % len(TOPICS)], cdr_payload(i, payload_size, content), START_NS + i * STEP_NS)
        for i in range(count)
    ]
    return dict.fromkeys(TOPICS, FLOAT64), messages


def recorded_messages(bag_dir: Path, count: int) -> tuple[Topics, Messages]:
    """The messages of the bag in ``bag_dir``, repeated later in time up to ``count``."""
    with open(next(bag_dir.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        recorded = [(c.topic, m.data, m.log_time) for _, c, m in reader.iter_messages()]
    topics = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        topics[channel.topic] = (schema.name, schema.data.decode("utf-8"))
    span_ns = recorded[-1][2] - recorded[0][2] + STEP_NS
    repeated = itertools.islice(itertools.cycle(recorded), count)
    messages = [
        (topic, data, log_ns + (i // len(recorded)) * span_ns)
        for i, (topic, data, log_ns) in enumerate(repeated)
    ]
    return topics, messages


def open_bag(bag_dir: Path, topics: Topics, compression: str) -> tuple[BagWriter, dict[str, int]]:
    """A new bag in ``bag_dir`` with ``topics``; the writer and each topic's channel id."""
    writer = BagWriter(bag_dir, compression=compression)
    channels = {
        name: writer.add_topic(name, type_name, schema_text, [qos_profile()])
        for name, (type_name, schema_text) in topics.items()
    }
    return writer, channels


def microseconds_per_message(
    bag_dir: Path, topics: Topics, messages: Messages, compression: str
) -> float:
    """Write ``messages`` into a new bag in ``bag_dir``; return the cost per message in us."""
    writer, channels = open_bag(bag_dir, topics, compression)
    calls = [(channels[topic], data, log_time_ns) for topic, data, log_time_ns in messages]
    write = writer.write
    start = time.perf_counter()
    for channel, data, log_time_ns in calls:
        write(channel, data, log_time_ns)
    writer.flush()
    elapsed_s = time.perf_counter() - start
    writer.close()
    return elapsed_s / len(calls) * 1e6


def batched_us(
    bag_dir: Path, topics: Topics, messages: Messages, compression: str
) -> tuple[float, float]:
    """Write ``messages`` into a new bag in ``bag_dir`` with ``write_batch``, TICK_MESSAGES at
    a time; return the cost per message (the final flush included) and the longest batch, in
    us."""
    writer, channels = open_bag(bag_dir, topics, compression)
    calls = [(channels[topic], data, log_ns, log_ns) for topic, data, log_ns in messages]
    batches = [calls[start:start + TICK_MESSAGES] for start in range(0, len(calls), TICK_MESSAGES)]
    longest_s = 0.0
    start_s = time.perf_counter()
    for batch in batches:
        begin = time.perf_counter()
        writer.write_batch(batch)
        longest_s = max(longest_s, time.perf_counter() - begin)
    writer.flush()
    elapsed_s = time.perf_counter() - start_s
    writer.close()
    return elapsed_s / len(calls) * 1e6, longest_s * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--messages", type=int, default=50_000, help="per measurement")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    parser.add_argument("--content", default="state", choices=("state", "noise"))
    parser.add_argument("--replay", type=Path, metavar="BAG_DIR", help="also a recorded bag")
    args = parser.parse_args()
    cases = {
        f"{size:4d}-byte payload": synthetic_messages(size, args.messages, args.content)
        for size in PAYLOAD_SIZES
    }
    if args.replay:
        cases[f"replay of {args.replay.name}"] = recorded_messages(args.replay, args.messages)
    results: dict[str, list[float]] = {name: [] for name in cases}
    batched: dict[str, list[float]] = {name: [] for name in cases}
    pauses: dict[str, list[float]] = {name: [] for name in cases}
    with tempfile.TemporaryDirectory() as work:
        for repeat in range(args.repeats):  # interleaved, so machine noise hits all alike
            for index, (name, (topics, messages)) in enumerate(cases.items()):
                bag_dir = Path(work) / f"bag_{index}_{repeat}"
                us = microseconds_per_message(bag_dir, topics, messages, args.compression)
                results[name].append(us)
                per_message_us, longest_us = batched_us(
                    Path(work) / f"batched_{index}_{repeat}", topics, messages, args.compression)
                batched[name].append(per_message_us)
                pauses[name].append(longest_us)
    print(
        f"BagWriter: {args.compression}, {args.content} payloads, {args.messages} messages, "
        f"median of {args.repeats}; budget {TARGET_US} us/message"
    )
    for name, values in results.items():
        write_us, batch_us = statistics.median(values), statistics.median(batched[name])
        print(
            f"{name}: write {write_us:6.3f} us/message ({_verdict(write_us)}), write_batch "
            f"of {TICK_MESSAGES} {batch_us:6.3f} us/message ({_verdict(batch_us)}), longest "
            f"batch {statistics.median(pauses[name]):7.1f} us"
        )


def _verdict(us_per_message: float) -> str:
    return "meets" if us_per_message <= TARGET_US else "MISSES"


if __name__ == "__main__":
    main()
