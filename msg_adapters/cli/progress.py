"""The CLI's progress bars: tqdm on stderr with rate and time left, only when stderr is a
terminal (CI logs stay clean) and never with --quiet."""

import argparse
import sys

from tqdm import tqdm


def add_quiet_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (there is none unless stderr is a terminal)")


class ProgressBar:
    """A bar over `total` units (seconds of a run or a bag, bytes of a file): call
    `advance_to(done)` with how far the work has got (and the total, where it is learnt
    only then); `restart(description)` begins again from 0 (a replay's next pass);
    `close()` (or the with block's end) takes it off the terminal. Silent when disabled."""

    def __init__(self, total: float, *, unit: str, description: str, quiet: bool):
        self._bar = tqdm(total=total, unit=unit, desc=description, file=sys.stderr,
                         disable=quiet or not sys.stderr.isatty(), leave=False,
                         dynamic_ncols=True, unit_scale=unit == "B", mininterval=0.25,
                         bar_format=None if unit == "B" else _SECONDS_FORMAT)
        self._done = 0.0

    def advance_to(self, done: float, total: float | None = None) -> None:
        if total is not None and total != self._bar.total:
            self._bar.total = total
            self._bar.refresh()
        if done > self._done:
            self._bar.update(done - self._done)
            self._done = done

    def restart(self, description: str) -> None:
        self._bar.set_description_str(description, refresh=False)
        self._bar.reset()
        self._done = 0.0

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


_SECONDS_FORMAT = ("{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                   "[{elapsed}<{remaining}, {rate_fmt}]")
"""Seconds of a run shown with one decimal (tqdm's default would print 12.345678/60)."""
