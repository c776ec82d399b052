"""The package builds with colcon as an ament_python package, and installs what
`ros2 run` and `ros2 launch` need."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support import ROOT


def test_colcon_build_installs_the_ros_package(tmp_path):
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail("colcon is not installed: run .ci/setup")
    workspace = tmp_path / "ws"
    (workspace / "src").mkdir(parents=True)
    shutil.copytree(ROOT, workspace / "src" / "clutch_sim",
                    ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log",
                                                  "__pycache__", "*.egg-info"))
    result = subprocess.run([str(colcon), "build"],
                            cwd=workspace, capture_output=True, text=True, timeout=300,
                            check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = workspace / "install" / "clutch_sim"
    for script in ("clutch_sim_node", "clutch-sim", "clutch-sim-controller"):
        assert (prefix / "lib" / "clutch_sim" / script).exists(), script  # for ros2 run
    share = prefix / "share" / "clutch_sim"
    assert (share / "package.xml").exists()
    assert (share / "launch" / "clutch_sim.launch.py").exists()
    assert (share / "config" / "cone_clutch.yaml").exists()
    assert (share / "config" / "scenarios" / "engagement.yaml").exists()
    assert (share / "config" / "drivelines" / "dct.yaml").exists()
    assert (share / "config" / "drivelines" / "scenarios" / "dct_upshift.yaml").exists()
    assert (share / "config" / "ros2_control" / "clutch_sim_ros2_control.launch.py").exists()
    assert (share / "config" / "ros2_control" / "clutch_sim.ros2_control.xacro").exists()
    assert list(prefix.rglob("msg_adapters/fastdds_prompt_acks.xml"))
    index = prefix / "share" / "ament_index" / "resource_index" / "packages" / "clutch_sim"
    assert index.exists()


def test_launch_file_is_valid_python_with_the_contract_names():
    source = (ROOT / "launch" / "clutch_sim.launch.py").read_text()
    compile(source, "clutch_sim.launch.py", "exec")
    assert 'namespace="clutch"' in source and 'executable="clutch_sim_node"' in source
    assert 'name="clutch_sim"' in source
