"""Ctrl-C between ticks: while a run writes a CSV or a bag, SIGINT only notes the request,
and the run stops after the tick in progress has been written whole (an interrupt inside a
chunk write would lose the chunk's records)."""

import signal

from clutch_sim.run.session import Tick


class StopBetweenTicks:
    """A context in which SIGINT is held until `observe` (the run's last tick observer)
    sees the next tick out, then raised there as KeyboardInterrupt."""

    def __init__(self):
        self._requested = False
        self._previous = None

    def __enter__(self) -> "StopBetweenTicks":
        self._previous = signal.signal(signal.SIGINT, self._note)
        return self

    def __exit__(self, *exc_info) -> None:
        signal.signal(signal.SIGINT, self._previous)

    def _note(self, _signum, _frame) -> None:
        self._requested = True

    def observe(self, _tick: Tick) -> None:
        if self._requested:
            raise KeyboardInterrupt
