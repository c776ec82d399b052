"""One MCAP file in rosbag2's layout, the building block of the bag writer and of recovery."""

from __future__ import annotations

from pathlib import Path

from clutch_sim import __version__
from clutch_sim.bag.mcap_records import ChunkedMcapWriter
from clutch_sim.bag.metadata import (
    ROSBAG2_MCAP_METADATA_NAME,
    BagSummary,
    TopicCount,
    qos_profiles_yaml,
    serialized_metadata,
)

LIBRARY = f"clutch_sim/{__version__}"
"""Library string of the MCAP header."""

_PROFILE = "ros2"
_SCHEMA_ENCODING = "ros2msg"
_MESSAGE_ENCODING = "cdr"

COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": ""}
"""The bag's compression names and the MCAP chunk compression each stands for."""


class McapBagFile(ChunkedMcapWriter):
    """One MCAP file in rosbag2's layout being written, with what rosbag2's metadata needs.

    Package-internal building block of :class:`BagWriter` and of recovery; it does no
    directory handling, no time-based flushing and no state checks. Messages go through the
    inherited :meth:`~ChunkedMcapWriter.write` (channel id, CDR bytes, log time and
    publish time in nanoseconds), as do :meth:`~ChunkedMcapWriter.add_metadata`,
    :meth:`~ChunkedMcapWriter.flush` and :meth:`~ChunkedMcapWriter.abandon`.
    """

    def __init__(self, path: Path, compression: str, *, file_name: str) -> None:
        """Create ``path`` (truncating it) and write the MCAP header.

        :param compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
        :param file_name: name of the file in the bag metadata; differs from
            ``path.name`` while a file is written under a temporary name.
        :raises OSError: when the file cannot be created.
        """
        super().__init__(
            path, profile=_PROFILE, library=LIBRARY, compression=COMPRESSION[compression]
        )
        self.flush()  # the header reaches the OS at once, so even an early kill is an MCAP
        self.path = path
        self.file_name = file_name
        self._schema_ids: dict[str, int] = {}
        self._topics: dict[int, TopicCount] = {}

    @property
    def topic_names(self) -> set[str]:
        """Names of the topics added so far."""
        return {topic.name for topic in self._topics.values()}

    def add_topic(
        self,
        name: str,
        type_name: str,
        schema_text: str,
        qos_profiles: list[dict],
        type_description_hash: str = "",
    ) -> int:
        """Register the schema (once per type) and a channel for ``name``; return its id."""
        schema_id = self._schema_ids.get(type_name)
        if schema_id is None:
            schema_id = self.add_schema(type_name, _SCHEMA_ENCODING, schema_text.encode("utf-8"))
            self._schema_ids[type_name] = schema_id
        channel_metadata = {
            "offered_qos_profiles": qos_profiles_yaml(qos_profiles),
            "topic_type_hash": type_description_hash,
        }
        channel_id = self.add_channel(name, _MESSAGE_ENCODING, schema_id, channel_metadata)
        self._topics[channel_id] = TopicCount(
            name, type_name, list(qos_profiles), 0, type_description_hash
        )
        return channel_id

    def summary(self) -> BagSummary:
        """Return the counts and time range written so far."""
        counts = self.message_counts()
        topics = [
            TopicCount(t.name, t.type_name, t.qos_profiles, counts[cid], t.type_description_hash)
            for cid, t in self._topics.items()
        ]
        start_ns, end_ns = self.log_time_range() or (None, None)
        return BagSummary(self.file_name, topics, start_ns, end_ns)

    def finish(self) -> BagSummary:
        """Write rosbag2's metadata record, the MCAP summary and footer; close the file."""
        summary = self.summary()
        self.add_metadata(
            ROSBAG2_MCAP_METADATA_NAME, {"serialized_metadata": serialized_metadata(summary)}
        )
        super().finish()
        return summary
