"""Where a bag file's compression and writes run: inline, or on a writer thread.

zstd and file writes release the GIL, so on a thread of their own they run beside a
real-time loop instead of inside its ticks. Jobs run one at a time in the order they were
given, so the file holds the same bytes either way.
"""

import os
import queue
import threading
from collections.abc import Callable

MAX_PENDING_JOBS = 512
"""Jobs a writer thread may fall behind by: 512 blocks of 16 KiB, several seconds of a 1 kHz
node's recording. Beyond it the disk cannot keep up, and the writer says so."""


class WriterBehindError(OSError):
    """The writer thread is MAX_PENDING_JOBS behind: the disk cannot keep up."""


class InlineLane:
    """Runs each job at once, in the caller's thread."""

    def run(self, job: Callable, *args) -> None:
        job(*args)

    def drain(self) -> None:
        """Nothing is ever pending."""

    def close(self) -> None:
        """Nothing to stop."""


class ThreadLane:
    """Runs the jobs in order on one writer thread with normal scheduling (never the real-time
    loop's SCHED_FIFO, so it cannot starve the middleware's threads on a small machine). The
    first job that fails stops the lane: its error is raised by the next run() or drain()."""

    def __init__(self, name: str):
        self._jobs: queue.Queue = queue.Queue(MAX_PENDING_JOBS)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)
        self._thread.start()

    def run(self, job: Callable, *args) -> None:
        self._raise_error()
        try:
            self._jobs.put_nowait((job, args))
        except queue.Full:
            raise WriterBehindError(
                f"the disk cannot keep up: {MAX_PENDING_JOBS} writes waiting") from None

    def drain(self) -> None:
        """Wait until every job given so far has run; raise the error of one that failed."""
        self._jobs.join()
        self._raise_error()

    def close(self) -> None:
        """Let the jobs given so far run, then end the thread."""
        self._jobs.put((None, ()))
        self._thread.join()

    def _raise_error(self) -> None:
        if self._error is not None:
            raise self._error

    def _serve(self) -> None:
        _normal_scheduling()
        while True:
            job, args = self._jobs.get()
            try:
                if job is None:
                    return
                if self._error is None:
                    job(*args)
            except BaseException as error:  # handed to the caller's thread, not lost
                self._error = error
            finally:
                self._jobs.task_done()


def _normal_scheduling() -> None:
    """Put the calling thread under SCHED_OTHER (a thread inherits its creator's policy)."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass  # not Linux, or not allowed: it keeps what it inherited
