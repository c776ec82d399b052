"""Make ROS 2 from PyPI wheels find its own files without a sourced setup script.

Imported before rclpy by every ROS-facing entry point. On a Jazzy install from distribution
packages AMENT_PREFIX_PATH is already set by `setup.bash` and nothing changes.
"""

import os
import sys
from pathlib import Path


def ensure_ament_prefix_path() -> None:
    """Point AMENT_PREFIX_PATH at this interpreter's prefix when it holds an ament index."""
    if os.environ.get("AMENT_PREFIX_PATH"):
        return
    if (Path(sys.prefix) / "share" / "ament_index").is_dir():
        os.environ["AMENT_PREFIX_PATH"] = sys.prefix


ensure_ament_prefix_path()
