"""Which files a rosbag2 bag directory holds, and how to find its MCAP file.

A bag directory ``DIR`` holds ``DIR/metadata.yaml`` and ``DIR/<basename(DIR)>_0.mcap``
(rosbag2's names). A directory that was renamed after recording still holds one
``*_0.mcap`` file under its old name: that one is the bag's file.
"""

import os
import re
from pathlib import Path

from clutch_sim.bag.errors import BagError

INCOMPLETE_SUFFIX = ".incomplete"
"""Suffix of the kept original of a recovered MCAP file."""
RECOVERING_SUFFIX = ".recovering"
"""Suffix of the MCAP file while it is being rebuilt."""

_BAG_FILE_NAME = re.compile(
    r"(metadata\.yaml|\.metadata\.yaml\.tmp|.*\.mcap(\.incomplete|\.recovering)?)"
)


def mcap_file_name(bag_dir: str | os.PathLike) -> str:
    """Return the MCAP file name rosbag2 uses in ``bag_dir``: ``<basename>_0.mcap``."""
    return f"{Path(os.path.abspath(bag_dir)).name}_0.mcap"


def find_mcap_file(bag_dir: str | os.PathLike) -> Path:
    """Return ``<basename>_0.mcap`` of ``bag_dir``, or its only ``*_0.mcap`` file.

    :raises BagError: when ``bag_dir`` is no directory or holds no such single file.
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagError(f"bag {bag_dir}: no such directory")
    expected = bag_dir / mcap_file_name(bag_dir)
    if expected.is_file():
        return expected
    candidates = sorted(p for p in bag_dir.glob("*_0.mcap") if p.is_file())
    if len(candidates) != 1:
        found = "no" if not candidates else f"{len(candidates)}"
        raise BagError(
            f"bag {bag_dir}: {found} *_0.mcap files in it; expected {expected.name}"
        )
    return candidates[0]


def is_bag_file(path: Path) -> bool:
    """Whether ``path`` is a file a bag directory holds (metadata or MCAP, also leftovers)."""
    return path.is_file() and _BAG_FILE_NAME.fullmatch(path.name) is not None
