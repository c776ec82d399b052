"""A whole bag in memory: every message decoded, per topic, and the MCAP metadata records.

Uses mcap's reader with mcap_ros2's CDR decoders (pure Python, no ROS install needed), and
none of clutch_sim's own reading: the tests and the soak bench check bags with it. The
tools (review, resimulate, replay) stream bags with clutch_sim.bag.stream instead.
"""

import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from clutch_sim.bag.errors import BagError
from clutch_sim.bag.layout import find_mcap_file


@dataclass
class RecordedMessage:
    log_time_ns: int
    message: object  # decoded: attributes as in the ROS message
    index: int = 0  # its position among all messages read, in file order


@dataclass
class RecordedBag:
    path: Path
    topics: dict[str, list[RecordedMessage]] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    raw: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)

    def messages(self, topic: str) -> list[RecordedMessage]:
        return self.topics.get(topic, [])


def read_bag(bag_dir: str | Path, topics: set[str] | None = None,
             keep_raw: bool = False) -> RecordedBag:
    """All messages (of `topics`, if given), per topic in the order they were written (for
    our recordings that is also log-time order)."""
    path = find_mcap_file(bag_dir)
    bag = RecordedBag(Path(bag_dir))
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for record in reader.iter_metadata():
                bag.metadata[record.name] = dict(record.metadata)
            for index, (schema, channel, message, decoded) in enumerate(
                    reader.iter_decoded_messages(topics=sorted(topics) if topics else None,
                                                 log_time_order=False)):
                bag.types[channel.topic] = schema.name
                bag.topics.setdefault(channel.topic, []).append(
                    RecordedMessage(message.log_time, decoded, index))
                if keep_raw:
                    bag.raw.setdefault(channel.topic, []).append((message.log_time, message.data))
    except (McapError, struct.error, EOFError, ValueError) as error:  # a damaged file
        raise BagError(f"bag {bag_dir}: cannot read {path.name} ({error}); if the recording "
                       f"was killed, run 'clutch-sim recover {bag_dir}'") from None
    return bag
