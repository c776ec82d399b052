"""rosbag2 metadata in the layout ROS 2 Jazzy writes (bag format version 9).

Two texts come from here:

* ``offered_qos_profiles`` for an MCAP channel's metadata: the YAML text rosbag2 Jazzy
  stores there (``rosbag2_storage/src/rosbag2_storage/qos.cpp``,
  ``serialize_rclcpp_qos_vector`` with version 9: policy names as lower-case strings).
* ``metadata.yaml`` of a bag directory: the ``BagMetadata`` encoding of
  ``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` with the same key order, in the
  block style yaml-cpp emits (two-space indents, sequences indented under their key,
  ``""`` for empty strings, ``~`` for null).

All times are integers in nanoseconds; bag times are nanoseconds since the Unix epoch.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

BAG_FORMAT_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"
SERIALIZATION_FORMAT = "cdr"
METADATA_FILE_NAME = "metadata.yaml"
ROSBAG2_MCAP_METADATA_NAME = "rosbag2"
"""Name of the MCAP Metadata record in which rosbag2 stores the serialised bag metadata."""

TIME_POINT_MAX_NS = 2**63 - 1
"""Starting time rosbag2 records for a bag without messages (``nanoseconds::max()``)."""

DURATION_INFINITE = {"sec": 9223372036, "nsec": 854775807}
"""``RMW_DURATION_INFINITE`` as rosbag2 records an offered deadline, lifespan or lease."""

_RELIABILITY = ("reliable", "best_effort", "system_default", "best_available")
_DURABILITY = ("volatile", "transient_local", "system_default", "best_available")
_RESOLVER = yaml.resolver.Resolver()
_PLAIN_STRING = re.compile(r"[A-Za-z_/][A-Za-z0-9_./-]*")
"""Strings written unquoted: no YAML 1.1 or 1.2 reader takes them for a number."""


def qos_profile(
    reliability: str = "reliable", durability: str = "volatile", depth: int = 10
) -> dict:
    """Return one offered QoS profile as rosbag2 Jazzy records it (version-9 policy names).

    :param reliability: ``reliable``, ``best_effort``, ``system_default`` or ``best_available``.
    :param durability: ``volatile``, ``transient_local``, ``system_default`` or
        ``best_available``.
    :param depth: history depth (messages) of the ``keep_last`` history.
    :raises ValueError: for an unknown policy name or a negative depth.
    """
    if reliability not in _RELIABILITY:
        raise ValueError(f"reliability must be one of {_RELIABILITY}, not {reliability!r}")
    if durability not in _DURABILITY:
        raise ValueError(f"durability must be one of {_DURABILITY}, not {durability!r}")
    if depth < 0:
        raise ValueError(f"depth must be >= 0, not {depth}")
    return {
        "history": "keep_last",
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(DURATION_INFINITE),
        "lifespan": dict(DURATION_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(DURATION_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def qos_profiles_yaml(profiles: list[dict]) -> str:
    """Return the ``offered_qos_profiles`` MCAP channel-metadata value for ``profiles``."""
    return to_yaml(profiles)


def parse_qos_profiles_yaml(text: str) -> list[dict]:
    """Parse an ``offered_qos_profiles`` channel-metadata value; ``[]`` if empty or invalid."""
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return profiles if isinstance(profiles, list) else []


@dataclass(frozen=True)
class TopicCount:
    """One topic of a bag and the number of messages written on it."""

    name: str
    type_name: str
    """Message type such as ``std_msgs/msg/Float64``."""
    qos_profiles: list[dict] = field(default_factory=list)
    message_count: int = 0
    type_description_hash: str = ""
    """``RIHS01_...`` type hash, or empty when unknown."""


@dataclass(frozen=True)
class BagSummary:
    """What ``metadata.yaml`` describes: one storage file and its topics."""

    file_name: str
    """Name of the MCAP file inside the bag directory, e.g. ``run_0.mcap``."""
    topics: list[TopicCount]
    start_time_ns: int | None
    """Smallest message log time, or None when there are no messages."""
    end_time_ns: int | None
    """Largest message log time, or None when there are no messages."""

    @property
    def message_count(self) -> int:
        """Total number of messages over all topics."""
        return sum(topic.message_count for topic in self.topics)


def bag_information(summary: BagSummary) -> dict:
    """Return the ``rosbag2_bagfile_information`` mapping for ``summary``, in Jazzy key order."""
    start_ns, duration_ns = _start_and_duration(summary)
    duration = {"nanoseconds": duration_ns}
    starting_time = {"nanoseconds_since_epoch": start_ns}
    return {
        "version": BAG_FORMAT_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": duration,
        "starting_time": starting_time,
        "message_count": summary.message_count,
        "topics_with_message_count": [_topic_information(t) for t in summary.topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [summary.file_name],
        "files": [
            {
                "path": summary.file_name,
                "starting_time": dict(starting_time),
                "duration": dict(duration),
                "message_count": summary.message_count,
            }
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


def serialized_metadata(summary: BagSummary) -> str:
    """Return the text rosbag2 stores under ``serialized_metadata`` in its MCAP Metadata record."""
    return to_yaml(bag_information(summary))


def metadata_yaml(summary: BagSummary) -> str:
    """Return the full text of ``metadata.yaml`` for ``summary``."""
    return to_yaml({"rosbag2_bagfile_information": bag_information(summary)}) + "\n"


def write_metadata_yaml(bag_dir: str | os.PathLike, summary: BagSummary) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (temporary file, then rename).

    :returns: the path written.
    :raises OSError: when the directory cannot be written.
    """
    path = Path(bag_dir) / METADATA_FILE_NAME
    tmp_path = path.with_name(f".{METADATA_FILE_NAME}.tmp")
    with open(tmp_path, "w", encoding="utf-8") as tmp_file:
        tmp_file.write(metadata_yaml(summary))
        tmp_file.flush()
        os.fsync(tmp_file.fileno())
    os.replace(tmp_path, path)
    return path


def _start_and_duration(summary: BagSummary) -> tuple[int, int]:
    """Return the starting time and the duration of ``summary`` in nanoseconds."""
    if summary.start_time_ns is None or summary.end_time_ns is None:
        return TIME_POINT_MAX_NS, 0
    return summary.start_time_ns, summary.end_time_ns - summary.start_time_ns


def _topic_information(topic: TopicCount) -> dict:
    """Return one ``topics_with_message_count`` entry."""
    return {
        "topic_metadata": {
            "name": topic.name,
            "type": topic.type_name,
            "serialization_format": SERIALIZATION_FORMAT,
            "offered_qos_profiles": topic.qos_profiles,
            "type_description_hash": topic.type_description_hash,
        },
        "message_count": topic.message_count,
    }


def to_yaml(value: dict | list) -> str:
    """Render a mapping or sequence in yaml-cpp block style, without a trailing newline."""
    if not value:
        return _empty(value)
    return "\n".join(_block_lines(value, 0))


def _block_lines(value: dict | list, indent: int) -> list[str]:
    """Return the lines of a non-empty mapping or sequence indented by ``indent`` spaces."""
    pad = " " * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, (dict, list)):
                lines.append(f"{pad}{_scalar(key)}:")
                nested = _block_lines(item, indent + 2) if item else [f"{pad}  {_empty(item)}"]
                lines.extend(nested)
            else:
                lines.append(f"{pad}{_scalar(key)}: {_scalar(item)}")
        return lines
    for item in value:
        if isinstance(item, (dict, list)) and item:
            nested = _block_lines(item, indent + 2)
            nested[0] = f"{pad}- {nested[0][indent + 2 :]}"
            lines.extend(nested)
        else:
            text = _empty(item) if isinstance(item, (dict, list)) else _scalar(item)
            lines.append(f"{pad}- {text}")
    return lines


def _empty(value: dict | list) -> str:
    """Render an empty mapping or sequence in flow style, as yaml-cpp does."""
    return "{}" if isinstance(value, dict) else "[]"


def _scalar(value: object) -> str:
    """Render a scalar: ``~``, ``true``/``false``, an integer, or a plain or quoted string."""
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if _PLAIN_STRING.fullmatch(text) and _resolves_to_string(text):
        return text
    return json.dumps(text)


def _resolves_to_string(text: str) -> bool:
    """Whether YAML reads ``text``, written plain, as a string (not a bool, number or null)."""
    tag = _RESOLVER.resolve(yaml.ScalarNode, text, (True, False))
    return tag == "tag:yaml.org,2002:str"
