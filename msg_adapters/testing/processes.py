"""Child processes that never outlive the test: stopped with a signal, then killed after a
timeout; killed by the kernel when the process that started them dies (Linux
PR_SET_PDEATHSIG: strictly, when the thread that started them ends, so start them from one
that outlives them, as pytest's main thread does), and by a finalizer when it exits without
stopping them."""

import ctypes
import os
import signal
import subprocess
import sys
import time
import weakref
from pathlib import Path

KILL_WAIT_S = 5.0  # a SIGKILLed process is gone long before this
_PR_SET_PDEATHSIG = 1
_POLL_S = 0.01


def ros_child_env(domain_id: int, **extra: str) -> dict[str, str]:
    """The environment of a ROS process the test starts: this process's, on `domain_id`,
    discovering on this machine only, with this package importable (pytest may have put it
    on sys.path without PYTHONPATH), `extra` on top. Without the test process's
    prompt-acknowledgement profile (msg_adapters/fastdds_prompt_acks.xml): a node's
    publishers would heartbeat every 5 ms for nothing."""
    package = Path(__file__).resolve().parents[1]
    paths = [path for path in os.environ.get("PYTHONPATH", "").split(os.pathsep) if path]
    python_path = os.pathsep.join(dict.fromkeys([str(package.parent), *paths]))
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": python_path}
    profile = env.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
    if profile and Path(profile).resolve() == package / "fastdds_prompt_acks.xml":
        del env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    return {**env, **extra}


class ProcessExited(RuntimeError):
    """A child exited while the test still needed it; the message holds its stderr."""


def _death_signal_setter():
    """A function for preexec_fn that makes the child get SIGKILL when its parent dies, or
    None off Linux. libc is looked up here, before any fork: in the child only the call
    itself runs."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def set_death_signal() -> None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the prctl took effect
            os._exit(1)
    return set_death_signal


def _kill_group(process: subprocess.Popen) -> None:
    """SIGKILL the child's process group (it leads one: start_new_session), so whatever it
    started dies too. Only while the child is unreaped: its id cannot be reused yet."""
    if process.returncode is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            process.wait(KILL_WAIT_S)
        except subprocess.TimeoutExpired:
            pass


class ManagedProcess:
    """`command` as a child in its own session, stdout and stderr in files of `log_dir`."""

    def __init__(self, name: str, command: list[str], env: dict[str, str], log_dir: Path,
                 cwd: str | Path | None = None):
        self.name = name
        self.command = list(command)
        self.stdout_path = log_dir / f"{name}.stdout.log"
        self.stderr_path = log_dir / f"{name}.stderr.log"
        with open(self.stdout_path, "wb") as stdout, open(self.stderr_path, "wb") as stderr:
            self.popen = subprocess.Popen(self.command, env=env, cwd=cwd,
                                          stdin=subprocess.DEVNULL, stdout=stdout,
                                          stderr=stderr, start_new_session=True,
                                          preexec_fn=_death_signal_setter())
        self._finalizer = weakref.finalize(self, _kill_group, self.popen)

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def returncode(self) -> int | None:
        return self.popen.returncode

    def running(self) -> bool:
        return self._exit_status() is None

    def check_running(self, waiting_for: str) -> None:
        """Raise ProcessExited (with the stderr) if the child has exited."""
        code = self._exit_status()
        if code is not None:
            raise ProcessExited(f"{self.name} exited with code {code} while waiting for "
                                f"{waiting_for}; its stderr:\n{self.stderr_tail()}")

    def stderr_tail(self, limit_chars: int = 6000) -> str:
        try:
            text = self.stderr_path.read_text(errors="replace")
        except OSError as error:
            return f"(cannot read {self.stderr_path}: {error.strerror})"
        return text[-limit_chars:] if text.strip() else "(empty)"

    def stop(self, timeout_s: float = 5.0, sig: int = signal.SIGINT) -> int:
        """Send `sig` (SIGINT: the node closes its bag), wait up to `timeout_s`, then SIGKILL
        the whole process group; returns the exit code (negative: killed by that signal)."""
        if self._exit_status() is None:
            try:
                self.popen.send_signal(sig)
            except ProcessLookupError:
                pass
            deadline = time.monotonic() + timeout_s
            while self._exit_status() is None and time.monotonic() < deadline:
                time.sleep(_POLL_S)
        # Also when it exited on its own: what it started must not stay behind.
        _kill_group(self.popen)
        self._finalizer.detach()
        return self.popen.returncode

    def _exit_status(self) -> int | None:
        """The exit code once the child has exited, without reaping it (so the group can
        still be killed safely); None while it runs."""
        if self.popen.returncode is not None:
            return self.popen.returncode
        try:
            result = os.waitid(os.P_PID, self.popen.pid,
                               os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:
            return self.popen.poll()
        if result is None:
            return None
        if result.si_code == os.CLD_EXITED:
            return result.si_status
        return -result.si_status
