"""Paths and processes shared by the tests: the repository, its config folder, a ROS domain
id per test, and the project's commands run as real processes with hard timeouts."""

import fcntl
import itertools
import math
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
_domain_counter = itertools.count()


def worker_domain_ids() -> range:
    """The ROS domain ids of this xdist worker's tests: 100-159 for gw0, 160-219 for gw1."""
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:] or 0)
    first_id = 100 + 60 * (worker % 2)
    return range(first_id, first_id + 60)


def unique_domain_id() -> int:
    """The worker's next id, round its range, that no DDS participant on this machine uses:
    another program's would cross-talk with the test. Call it before starting the test's
    own participants on it: they would count."""
    # The test kit's package imports rclpy: only tests that start ROS processes pay for it.
    from msg_adapters.testing.foreign_participants import domain_in_use

    ids = worker_domain_ids()
    for _ in ids:
        domain_id = ids[next(_domain_counter) % len(ids)]
        if not domain_in_use(domain_id):
            return domain_id
    raise RuntimeError(f"every ROS domain id {ids[0]}-{ids[-1]} has a DDS participant on it")


def child_env(domain_id: int | None = None, **extra: str) -> dict[str, str]:
    """The environment of a child process: this one's, the repository importable, and the
    ROS domain id when given."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), **extra}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # the test process's own (conftest.py)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


SHORT_ENGAGEMENT = """\
duration: 0.5
initial: {base_speed: 200.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 0.0], [0.1, 0.0], [0.3, 1500.0]]
"""
"""A 0.5 s engagement: a short bag with a command topic that changes, for CLI tests."""


# The transmission example of docs/drivelines.md (issue 23's configuration, verbatim): its
# `ros__parameters` body, for a parameters file.
TRANSMISSION_EXAMPLE = """\
driveline:
  shafts: [sun, ring, carrier, wheel]      # sun: the engine side
  clutches: [c_high, b_low]
  gears: []
  planetaries: [p1]
  springs: [halfshaft]
shafts:
  sun: {inertia: 0.3, torque: 50.0}
  ring: {inertia: 0.02}
  carrier: {inertia: 0.05}
  wheel: {inertia: 1.5, quadratic_drag: 0.02}
planetaries:
  p1: {sun: sun, ring: ring, carrier: carrier, ratio: 1.5}   # ratio = ring teeth / sun teeth
clutches:
  b_low: {base: ring, follower: ground}                      # a brake
  c_high: {base: sun, follower: ring}
springs:
  halfshaft: {base: carrier, follower: wheel, stiffness: 8000.0, damping: 5.0, initial_twist: 0.0}
"""


def parameters_file_text(body: str) -> str:
    """A ROS parameters file for any node name of `body` (a `ros__parameters` mapping)."""
    return "/**:\n  ros__parameters:\n" + "".join(f"    {line}\n" for line in body.splitlines())


class StubNode:
    """What diagnostics_message and the layouts ask of the node: the shipped namespace and
    name, a zero clock."""

    def __init__(self, clutch_names=()):
        self.clutch_names = list(clutch_names)  # none: the single clutch

    def get_fully_qualified_name(self) -> str:
        return "/clutch/clutch_sim"

    def get_clock(self):
        return self

    def now(self):
        return self

    def to_msg(self):
        from builtin_interfaces.msg import Time

        return Time()


def record_scenario(directory: Path, scenario_text: str = SHORT_ENGAGEMENT) -> tuple[Path, Path]:
    """The scenario file written in `directory` and the bag `clutch-sim simulate` recorded
    from it there."""
    scenario = directory / "short.yaml"
    scenario.write_text(scenario_text)
    result = run_cli("simulate", "--scenario", str(scenario), "--record",
                     str(directory / "bag"), timeout_s=60)
    assert result.returncode == 0, result.stderr
    return scenario, directory / "bag"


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


class TerminalRun:
    """`clutch-sim ARGS` with stderr on a pseudo-terminal 100 columns wide (tqdm draws
    nothing on one without a width) and stdout piped; every wait ends in a kill."""

    def __init__(self, *args: str, domain_id: int | None = None):
        terminal, child_side = pty.openpty()
        fcntl.ioctl(child_side, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        self.process = subprocess.Popen(cli_command(*args), cwd=ROOT, env=child_env(domain_id),
                                        stdout=subprocess.PIPE, stderr=child_side, text=True)
        os.close(child_side)
        self._terminal = terminal
        self.shown = ""  # everything written to the terminal so far

    def read_until(self, pattern: str, timeout_s: float = 60.0) -> None:
        """Read the terminal until `pattern` has shown on it."""
        deadline = time.monotonic() + timeout_s
        while not re.search(pattern, self.shown):
            if not self._read_some(deadline):
                self._fail(f"no {pattern!r} on the terminal")

    def finish(self, timeout_s: float = 60.0) -> tuple[int, str]:
        """Read the terminal to its end (the process has exited); its exit code and stdout."""
        deadline = time.monotonic() + timeout_s
        while self._read_some(deadline):
            pass
        if time.monotonic() > deadline:
            self._fail("the process did not exit")
        os.close(self._terminal)
        stdout, _ = self.process.communicate(timeout=timeout_s)
        return self.process.returncode, stdout

    def _read_some(self, deadline: float) -> bool:
        """Wait for output until `deadline` and take it; False at the terminal's end (every
        writer has exited) or at the deadline."""
        while time.monotonic() < deadline:
            if select.select([self._terminal], [], [], 0.5)[0]:
                try:
                    chunk = os.read(self._terminal, 4096)
                except OSError:  # EIO: the other side is closed
                    return False
                self.shown += chunk.decode(errors="replace")
                return bool(chunk)
        return False

    def _fail(self, what: str) -> None:
        self.process.kill()
        self.process.communicate(timeout=10)
        raise AssertionError(f"{what}: {self.shown!r}")


# The example engagement controller against a triggered plant: a command applies over the
# next period (test_engagement_controller.py, test_engagement_impaired.py).
TRIGGERED_LEAD_S = 0.0005


def noisy_settings(params) -> dict:
    """What the controller is told of the impairments: the measured slip's noise (the two
    speeds' noise and their quantisation, a uniform error of q^2 / 12 each, independent) and
    the command link's delay, added to the triggered lead (the command acts that much later)."""
    items = {item.name: item for item in params.impairments.items}
    variance = sum(items[name].noise_std ** 2 + items[name].quantization ** 2 / 12.0
                   for name in ("base_speed_sensor", "follower_speed_sensor"))
    link_delay_s = items["force_link"].delay_periods / params["sim.publish_rate"]
    return {"slip_noise_rad_s": math.sqrt(variance),
            "feedforward_lead_s": TRIGGERED_LEAD_S + link_delay_s}
