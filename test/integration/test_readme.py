"""The README's examples, run as written: the controller against a real lockstep node (a
newcomer's first program must work, and give the momentum-conserving lock speed), and the
test of a controller team through the clutch_plant fixture, as pytest runs a team's file."""

import os
import re
import subprocess
import sys

import pytest

from support import ROOT, NodeProcess, child_env, unique_domain_id

BASE_INERTIA_KG_M2, FOLLOWER_INERTIA_KG_M2 = 0.1, 0.2  # config/cone_clutch.yaml defaults
BASE_SPEED_RAD_S = 200.0


def readme_python(heading: str) -> str:
    """The first python block after `heading`."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index(heading):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def readme_controller() -> str:
    return readme_python("## A controller in 15 lines")


def test_the_readme_controller_locks_the_clutch_at_the_common_speed(tmp_path):
    script = tmp_path / "controller.py"
    script.write_text(readme_controller())
    domain_id = unique_domain_id()
    node = NodeProcess(domain_id, ["-r", "__ns:=/clutch", "-p", "sim.mode:=lockstep",
                                   "-p", f"initial.base_speed:={BASE_SPEED_RAD_S}"])
    try:
        done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              timeout=60, env=child_env(domain_id), check=False)
    finally:
        node.stop()
    assert done.returncode == 0, done.stderr
    speeds = [float(v) for v in re.findall(r"[-\d.e]+", done.stdout.split(":", 1)[1])]
    common = BASE_INERTIA_KG_M2 * BASE_SPEED_RAD_S / (BASE_INERTIA_KG_M2
                                                      + FOLLOWER_INERTIA_KG_M2)
    assert speeds == pytest.approx([common, common], rel=1e-9)


def test_the_readme_fixture_test_passes_as_a_teams_test_file(tmp_path):
    test_file = readme_python("## Testing a controller: the clutch_plant fixture")
    assert len(test_file.strip().splitlines()) < 15
    (tmp_path / "test_team.py").write_text(test_file)
    env = {key: value for key, value in os.environ.items() if not key.startswith("PYTEST_")}
    done = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                           "test_team.py"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0 and "1 passed" in done.stdout, done.stdout + done.stderr
    assert not (tmp_path / "clutch_sim_bags").exists()  # a passing test keeps no bag
