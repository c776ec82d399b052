"""Shared helpers: running the project's console commands as real processes."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


def run_cli(*args: str, timeout_s: float = 120.0, cwd: Path | None = None,
            env: dict | None = None) -> subprocess.CompletedProcess:
    """`clutch-sim ARGS` in a fresh interpreter, with a hard timeout."""
    return subprocess.run([sys.executable, "-m", "msg_adapters.cli", *args], cwd=cwd or ROOT,
                          capture_output=True, text=True, timeout=timeout_s,
                          env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
                          check=False)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def lockstep_node():
    """Factory: start a lockstep node in namespace /clutch with extra ROS args, return a
    ready Controller. Everything is stopped at the end of the test."""
    from node_harness import Controller, NodeProcess, unique_domain_id

    started = []

    def start(*ros_args: str, namespace: str = "/clutch", mode: str = "lockstep",
              file_size_limit_bytes: int | None = None):
        domain_id = unique_domain_id()
        process = NodeProcess(domain_id, ["-r", f"__ns:={namespace}", "-p",
                                          f"sim.mode:={mode}", *ros_args],
                              file_size_limit_bytes)
        controller = Controller(domain_id, namespace)
        started.append((process, controller))
        controller.wait_ready(process)
        return controller, process

    yield start
    for process, controller in started:
        controller.close()
        process.stop()
