"""results.csv: one row per run, sorted by index, every cell written the same way whatever
ran it (floats as repr, booleans as true/false, an empty cell for what does not apply), so
the file is byte-identical for the same spec.

While a sweep runs, rows are appended as runs finish (a stopped sweep keeps them); at its
end the file is rewritten sorted. `read_rows` reads either back, for --resume."""

import csv
import io
import os
from pathlib import Path

from clutch_sim.config.driveline import Driveline
from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.sweep.metrics import metric_columns
from clutch_sim.sweep.runner import RunResult
from clutch_sim.sweep.spec import SweepSpec

# The files of a sweep's directory (DIR): the table, the spec as resolved, the kept bags.
RESULTS_FILE = "results.csv"
SPEC_FILE = "spec.yaml"
BAGS_DIR = "bags"
INDEX = "index"
FAILURE = "failure"


def columns(spec: SweepSpec, driveline: Driveline | None) -> list[str]:
    return [INDEX, *spec.vary, *metric_columns(spec.metrics, driveline), FAILURE]


def cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if value == value and abs(value) != float("inf") else ""
    return str(value)


def row_cells(result: RunResult, header: list[str]) -> list[str]:
    known = {INDEX: result.index, **result.values, **result.metrics, FAILURE: result.failure}
    return [cell(known.get(name)) for name in header]


def _line(cells: list[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(cells)
    return buffer.getvalue()


class ResultsTable:
    """results.csv at `path` with `header`: `add` appends a finished run's row at once,
    `finish` rewrites the file sorted by index. `rows` holds every row so far, by index
    (those read back by `resume` too)."""

    def __init__(self, path: str | Path, header: list[str], rows: dict[int, list[str]]):
        self.path = Path(path)
        self.header = header
        self.rows = dict(rows)
        self._file = self.path.open("a", encoding="utf-8", newline="")
        if self._file.tell() == 0:
            self._file.write(_line(header))

    @classmethod
    def resume(cls, path: str | Path, header: list[str]) -> "ResultsTable":
        """The table at `path` with the complete rows it holds, rewritten without a last line
        cut short (the rows appended next would continue it)."""
        if not Path(path).exists():
            return cls(path, header, {})
        rows = read_rows(path, header)
        _write_sorted(Path(path), header, rows)
        return cls(path, header, rows)

    def add(self, result: RunResult) -> None:
        cells = row_cells(result, self.header)
        self.rows[result.index] = cells
        self._file.write(_line(cells))
        self._file.flush()

    def finish(self) -> None:
        """Close the file, rewritten with the rows sorted by index (atomically)."""
        self._file.close()
        _write_sorted(self.path, self.header, self.rows)


def _write_sorted(path: Path, header: list[str], rows: dict[int, list[str]]) -> None:
    """`path` rewritten with `rows` sorted by index, atomically."""
    partial = path.with_suffix(".csv.partial")
    with partial.open("w", encoding="utf-8", newline="") as out:
        out.write(_line(header))
        for index in sorted(rows):
            out.write(_line(rows[index]))
    os.replace(partial, path)


def read_rows(path: str | Path, header: list[str]) -> dict[int, list[str]]:
    """The complete rows of a results.csv by index (a last line cut short by a killed sweep
    is left out: that run is run again); its header must be `header`."""
    text = Path(path).read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    lines = list(csv.reader(io.StringIO(text)))
    if not lines or lines[0] != header:
        raise ConfigFileError(f"results '{path}': its columns are not the spec's "
                              f"({', '.join(header)})")
    rows = {}
    for cells in lines[1:]:
        if len(cells) != len(header) or not cells[0].isdigit():
            raise ConfigFileError(f"results '{path}': a row is not {len(header)} cells "
                                  "beginning with the run's index")
        rows[int(cells[0])] = cells
    return rows
