"""Finding the shipped config files: installed (colcon, ros2 run) or in the source tree
(an editable pip install, which does not install data files)."""

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

SOURCE_TREE = Path(__file__).resolve().parents[1]


def config_file(relative: str) -> Path:
    """`config/<relative>` of the installed package, else of the source tree."""
    try:
        installed = Path(get_package_share_directory("clutch_sim")) / "config" / relative
        if installed.exists():
            return installed
    except (PackageNotFoundError, ValueError):
        pass
    return SOURCE_TREE / "config" / relative
