"""The README's controller example, run as written against a real lockstep node: a
newcomer's first program must work, and give the momentum-conserving lock speed."""

import re
import subprocess
import sys

import pytest

from support import ROOT, NodeProcess, child_env, unique_domain_id

BASE_INERTIA_KG_M2, FOLLOWER_INERTIA_KG_M2 = 0.1, 0.2  # config/cone_clutch.yaml defaults
BASE_SPEED_RAD_S = 200.0


def readme_controller() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## A controller in 15 lines"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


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
