"""Paths and processes shared by the tests: the repository, its config folder, a ROS domain
id per test, and the project's commands run as real processes with hard timeouts."""

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
_domain_counter = itertools.count()


def unique_domain_id() -> int:
    """Distinct per xdist worker and per call: 100-159 for worker 0, 160-219 for gw1."""
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:] or 0)
    return 100 + 60 * (worker % 2) + next(_domain_counter) % 60


def child_env(domain_id: int | None = None, **extra: str) -> dict[str, str]:
    """The environment of a child process: this one's, the repository importable, and the
    ROS domain id when given."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), **extra}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # the test process's own (conftest.py)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def cli_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.cli", *args]


def node_command(*ros_args: str) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.node", "--ros-args", *ros_args]


def run_cli(*args: str, timeout_s: float = 120.0, cwd: Path | None = None,
            env: dict | None = None) -> subprocess.CompletedProcess:
    """`clutch-sim ARGS` in a fresh interpreter, with a hard timeout."""
    return subprocess.run(cli_command(*args), cwd=cwd or ROOT, capture_output=True, text=True,
                          timeout=timeout_s, env={**child_env(), **(env or {})}, check=False)


class ChildProcess:
    """A project command as its own process, its output captured; every way out of it ends
    in a kill if the process does not exit in time, so nothing hangs CI."""

    def __init__(self, command: list[str], domain_id: int | None = None):
        self.process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True,
                                        env=child_env(domain_id, PYTHONUNBUFFERED="1"))
        self.stdout = self.stderr = ""

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 5.0) -> tuple[int, float]:
        """Send `sig`; returns (exit code, seconds until it exited). Kills after timeout."""
        start = time.monotonic()
        if self.process.poll() is None:
            self.process.send_signal(sig)
        try:
            code = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            code = self.process.wait(timeout=5)
        return code, time.monotonic() - start

    def finish(self, timeout_s: float = 5.0) -> int:
        """Wait for the exit and collect the output; kills the process (and raises
        TimeoutExpired) if it has not exited within `timeout_s`."""
        try:
            self.stdout, self.stderr = self.process.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise
        return self.process.returncode

    def kill(self) -> None:
        """Kill the process if it still runs, and collect its output."""
        if self.process.poll() is None:
            self.process.kill()
            self.stdout, self.stderr = self.process.communicate(timeout=5)

    def output(self) -> tuple[str, str]:
        """(stdout, stderr) of a process that has exited."""
        self.stdout, self.stderr = self.process.communicate(timeout=5)
        return self.stdout, self.stderr


class NodeProcess(ChildProcess):
    """The node under test on `domain_id`, with `ros_args` after --ros-args.

    `file_size_limit_bytes` caps every file the node writes (RLIMIT_FSIZE, set by util-linux
    prlimit, which then executes the node): past it writes fail as on a full disk."""

    def __init__(self, domain_id: int, ros_args: list[str],
                 file_size_limit_bytes: int | None = None):
        command = node_command(*ros_args)
        if file_size_limit_bytes is not None:
            command = ["prlimit", f"--fsize={file_size_limit_bytes}", "--", *command]
        super().__init__(command, domain_id)
