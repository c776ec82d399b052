"""Full ``ros2msg`` message definitions, as rosbag2 embeds them in MCAP schemas.

The text for a type is its own ``.msg`` file followed, for each dependency, by a line of
80 ``=`` characters, a line ``MSG: pkg/Name`` and that dependency's ``.msg`` text, with
dependencies of dependencies included recursively and each type only once. This follows
rosbag2 Jazzy's ``LocalMessageDefinitionSource::get_full_text``: dependencies are taken in
sorted order per definition, depth first, and each is preceded by a newline.

``.msg`` files are found with ``ament_index_python`` (``<share>/<pkg>/msg/<Name>.msg``).
No rclpy import, so this works anywhere the message packages' share directories are on the
ament index (``AMENT_PREFIX_PATH``, which ``msg_adapters.ros_env`` sets for wheel installs).
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

import msg_adapters.ros_env  # noqa: F401  (the ament index of a wheel install)

DELIMITER_LINE = "=" * 80

_TYPE_NAME = re.compile(r"([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)


class DefinitionNotFoundError(LookupError):
    """No ``.msg`` file for a message type (or its package is not on the ament index)."""


@functools.cache
def message_definition(type_name: str) -> str:
    """Return the full ``ros2msg`` schema text for ``type_name``.

    :param type_name: ``pkg/msg/Name`` (or ``pkg/Name``), e.g. ``sensor_msgs/msg/JointState``.
    :raises DefinitionNotFoundError: when the type or one of its dependencies has no .msg file.
    """
    root = _short_name(type_name)
    return _text_with_dependencies(root, seen={root})


@functools.cache
def type_description_hash(type_name: str) -> str:
    """Return the ``RIHS01_...`` type hash of ``type_name``, or ``""`` when it is not installed.

    The hash is read from the ``<share>/<pkg>/msg/<Name>.json`` type description that
    rosidl installs next to the ``.msg`` file; rosbag2 records it as
    ``type_description_hash`` (and ``topic_type_hash`` in the MCAP channel).
    """
    package, name = _split(type_name)
    try:
        description = json.loads(_message_file(package, name, ".json").read_text("utf-8"))
    except (DefinitionNotFoundError, OSError, ValueError):
        return ""
    full_name = f"{package}/msg/{name}"
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return entry.get("hash_string", "")
    return ""


def _text_with_dependencies(short_name: str, seen: set[str]) -> str:
    """Return the .msg text of ``short_name`` followed by its not-yet-``seen`` dependencies."""
    package, name = _split(short_name)
    text = _msg_text(package, name)
    for dependency in _dependencies(text, package):
        if dependency in seen:
            continue
        seen.add(dependency)
        text += f"\n{DELIMITER_LINE}\nMSG: {dependency}\n"
        text += _text_with_dependencies(dependency, seen)
    return text


def _dependencies(text: str, package: str) -> list[str]:
    """Return the sorted non-primitive field types of a .msg text as ``pkg/Name``."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)


@functools.cache
def _msg_text(package: str, name: str) -> str:
    """Return the contents of ``<share>/<package>/msg/<name>.msg``."""
    path = _message_file(package, name, ".msg")
    try:
        return path.read_text("utf-8")
    except OSError as error:
        raise DefinitionNotFoundError(f"cannot read {path}: {error.strerror}") from None


def _message_file(package: str, name: str, suffix: str) -> Path:
    """Return the path of a message's interface file with ``suffix`` in its package share."""
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError):
        raise DefinitionNotFoundError(
            f"package {package!r} is not on the ament index (is AMENT_PREFIX_PATH set?)"
        ) from None
    path = Path(share) / "msg" / f"{name}{suffix}"
    if not path.is_file():
        raise DefinitionNotFoundError(f"no message definition {path}")
    return path


def _split(type_name: str) -> tuple[str, str]:
    """Split ``pkg/msg/Name`` or ``pkg/Name`` into ``(pkg, Name)``."""
    match = _TYPE_NAME.fullmatch(type_name)
    if match is None:
        raise DefinitionNotFoundError(
            f"message type {type_name!r} is not of the form 'pkg/msg/Name'"
        )
    return match.group(1), match.group(2)


def _short_name(type_name: str) -> str:
    """Return ``pkg/Name`` for ``pkg/msg/Name``."""
    package, name = _split(type_name)
    return f"{package}/{name}"
