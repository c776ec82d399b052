"""How a plant's messages are received: in the thread that waits for them, or in a thread
of its own. Either way every wait has a timeout, names what it waited for, and fails at once
with the stderr of a watched process that exits meanwhile."""

import threading
import time
from contextlib import contextmanager

POLL_S = 0.05  # how often a wait checks the watched processes (and a receiver its stop flag)


class Receiver:
    """Takes messages only while the test waits: for a plant that publishes nothing unasked
    (lockstep, stepped by the test itself), the fastest way, with no thread handing over."""

    def __init__(self, link, watched=()):
        self.link = link
        self.watched = list(watched)  # ManagedProcess objects that must keep running

    @contextmanager
    def reading(self):
        """Hold while reading the records (nothing else writes them here)."""
        yield

    def wait_until(self, done, timeout_s: float, what, services=()) -> None:
        """Receive until `done()` is true; TimeoutError after `timeout_s` naming `what` (a
        text, or a function that says what is still missing). `services`: those whose
        answers `done` needs."""
        deadline = time.monotonic() + timeout_s
        idle = False  # whether the last wait brought nothing: then check the processes
        while not done():
            if idle:
                self.check_processes(what)
            remaining_s = deadline - time.monotonic()
            if remaining_s <= 0:
                raise _timed_out(timeout_s, what)
            idle = not self.link.wait(int(min(remaining_s, POLL_S) * 1e9), services)
            self.link.take_all(services)

    def check_processes(self, what) -> None:
        for process in self.watched:
            if not process.running():
                process.check_running(_text(what))

    def close(self) -> None:
        """Stop receiving."""


class BackgroundReceiver(Receiver):
    """Takes messages as they come, in a thread, for a plant that publishes unasked
    (realtime, triggered, or a controller process that steps it): nothing piles up while
    the test does something else. Records are read and written under one lock."""

    def __init__(self, link, watched=()):
        super().__init__(link, watched)
        self._condition = threading.Condition()
        self._stopping = False
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="clutch_plant_receiver",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        timeout_ns = int(POLL_S * 1e9)
        try:
            while not self._stopping:
                self.link.wait(timeout_ns)  # unlocked: readers go on
                with self._condition:
                    self.link.take_all()
                    self._condition.notify_all()
        except BaseException as error:  # handed to the waiting thread
            with self._condition:
                self._error = error
                self._condition.notify_all()

    @contextmanager
    def reading(self):
        with self._condition:
            yield

    def wait_until(self, done, timeout_s: float, what, services=()) -> None:
        deadline = time.monotonic() + timeout_s  # this thread takes every service's answers
        with self._condition:
            while not done():
                if self._error is not None:
                    raise RuntimeError(f"receiving the plant's messages failed while waiting "
                                       f"for {_text(what)}") from self._error
                self.check_processes(what)
                remaining_s = deadline - time.monotonic()
                if remaining_s <= 0:
                    raise _timed_out(timeout_s, what)
                self._condition.wait(min(remaining_s, POLL_S))

    def close(self) -> None:
        self._stopping = True
        self._thread.join(timeout=5 * POLL_S + 1.0)


def _text(what) -> str:
    return what() if callable(what) else what


def _timed_out(timeout_s: float, what) -> TimeoutError:
    return TimeoutError(f"timed out after {timeout_s:g} s waiting for {_text(what)}")
