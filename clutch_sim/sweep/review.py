"""The review of a sweep: its table read back (DIR/results.csv, by table.read_rows, beside
the resolved DIR/spec.yaml) and the spread of each metric over the runs that did not fail.

The table's columns are `index`, the varied names in the spec's order, the metric columns
and `failure` (the reason a run failed, empty if it did not); the spec's `vary` tells the
varied names from the metric columns. An empty metric cell is a metric that does not apply
to the run. A failed run is counted, never dropped, but its cells are not in the spread: a run
stopped half way would drag it towards values no finished run has.
"""

import csv
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clutch_sim.config.params_file import ConfigFileError, read_yaml
from clutch_sim.sweep.table import FAILURE, INDEX, RESULTS_FILE, SPEC_FILE, read_rows

# The spread's percentiles besides min and max (numpy's linear interpolation).
PERCENTILES = {"p5": 5.0, "median": 50.0, "p95": 95.0}
# How the table writes a boolean metric (`stopped`; table.cell), read as 1 and 0.
BOOLEAN_CELLS = {"true": 1.0, "false": 0.0}
# Failure reasons listed in the text summary, the commonest first (reasons often name the
# run's own time or value, so there may be as many as failed runs).
MAX_FAILURE_LINES = 5


@dataclass(frozen=True)
class SweepTable:
    """A sweep's rows, column by column, in the table's row order."""
    path: Path
    indices: list[int]
    varied: dict[str, list]  # name -> a float per row, or a string per row (a choice of names)
    metrics: dict[str, list[float | None]]  # name -> a value per row, None where empty
    failures: list[str]  # per row, '' where the run did not fail

    @property
    def failed(self) -> list[bool]:
        return [bool(reason) for reason in self.failures]


@dataclass(frozen=True)
class MetricSpread:
    """One metric over the runs that did not fail and have a value for it."""
    name: str
    n: int
    failed: int
    min: float | None = None  # None: no value at all
    p5: float | None = None
    median: float | None = None
    p95: float | None = None
    max: float | None = None

    def to_dict(self) -> dict:
        return {key: getattr(self, key)
                for key in ("n", "failed", "min", *PERCENTILES, "max")}


def _varied_names(sweep_dir: Path) -> list[str]:
    spec_path = sweep_dir / SPEC_FILE
    if not spec_path.is_file():
        raise ConfigFileError(f"sweep '{sweep_dir}': no {SPEC_FILE} in it (is it the --out "
                              "directory of a clutch-sim sweep?)")
    spec = read_yaml(spec_path, "sweep spec")
    vary = spec.get("vary") if isinstance(spec, dict) else None
    if not isinstance(vary, dict):
        raise ConfigFileError(f"sweep spec '{spec_path}': no 'vary' mapping in it")
    return list(vary)


def _number(cell: str, where: str) -> float | None:
    """A metric cell as a float (None where empty); ConfigFileError naming `where` if it is
    not a finite number."""
    if cell == "":
        return None
    if cell in BOOLEAN_CELLS:
        return BOOLEAN_CELLS[cell]
    try:
        value = float(cell)
    except ValueError:
        raise ConfigFileError(f"{where}: {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise ConfigFileError(f"{where}: {cell!r} is not finite")
    return value


def _varied_column(cells: list[str]) -> list:
    """Floats if every cell is a number, else the cells as they are (a choice of names)."""
    try:
        return [float(cell) for cell in cells]
    except ValueError:
        return cells


def _split_header(header: list[str], varied: list[str], path: Path) -> tuple[list, list]:
    """(the varied columns, the metric columns) of a header that must read `index`, the
    varied names (in the table's order: the spec file's may be sorted), the metrics and
    `failure`."""
    varied_columns = header[1:1 + len(varied)]
    if header[:1] != [INDEX] or set(varied_columns) != set(varied) \
            or header[-1:] != [FAILURE] or len(header) < len(varied) + 2:
        raise ConfigFileError(
            f"sweep table '{path}': its columns {', '.join(header) or '(none)'} are not "
            f"'index', the varied names of {SPEC_FILE} ({', '.join(varied)}), the metrics "
            "and 'failure'")
    return varied_columns, header[1 + len(varied):-1]


def load_sweep_table(sweep_dir: str | Path) -> SweepTable:
    """Read DIR/results.csv with DIR/spec.yaml; ConfigFileError (one line naming the file)
    if either is missing or not a sweep's."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise ConfigFileError(f"sweep '{sweep_dir}': no such directory")
    varied = _varied_names(sweep_dir)
    path = sweep_dir / RESULTS_FILE
    if not path.is_file():
        raise ConfigFileError(f"sweep '{sweep_dir}': no {RESULTS_FILE} in it (has the sweep "
                              "finished a run yet?)")
    with path.open(newline="", encoding="utf-8") as file:
        header = next(csv.reader(file), [])
    varied, metric_names = _split_header(header, varied, path)
    rows = [cells for _, cells in sorted(read_rows(path, header).items())]
    columns = {name: [row[k] for row in rows] for k, name in enumerate(header)}
    indices = [int(cell) for cell in columns[INDEX]]
    metrics = {name: [_number(cell, f"sweep table '{path}', run {index}, {name}")
                      for index, cell in zip(indices, columns[name], strict=True)]
               for name in metric_names}
    return SweepTable(path, indices, {name: _varied_column(columns[name]) for name in varied},
                      metrics, columns[FAILURE])


def metric_spread(table: SweepTable, name: str) -> MetricSpread:
    """The spread of metric `name` over the runs that did not fail."""
    values = [value for value, failed in zip(table.metrics[name], table.failed, strict=True)
              if value is not None and not failed]
    spread = MetricSpread(name, len(values), sum(table.failed))
    if not values:
        return spread
    quantiles = np.percentile(values, list(PERCENTILES.values()))
    return MetricSpread(name, spread.n, spread.failed, min(values),
                        *(float(q) for q in quantiles), max(values))


@dataclass(frozen=True)
class SweepReview:
    table: SweepTable
    spreads: list[MetricSpread]

    @property
    def failure_counts(self) -> Counter:
        return Counter(reason for reason in self.table.failures if reason)

    def to_dict(self) -> dict:
        return {"runs": len(self.table.indices), "failed": sum(self.table.failed),
                "failures": dict(self.failure_counts.most_common()),
                "varied": list(self.table.varied),
                "metrics": {spread.name: spread.to_dict() for spread in self.spreads}}

    def format(self, label: str) -> str:
        """The summary as text: the runs, the failure reasons, a line per metric."""
        lines = [f"sweep {label}: {len(self.table.indices)} runs, "
                 f"{sum(self.table.failed)} failed"]
        reasons = self.failure_counts.most_common()
        lines += [f"  failed {count} x: {reason}"
                  for reason, count in reasons[:MAX_FAILURE_LINES]]
        if len(reasons) > MAX_FAILURE_LINES:
            lines.append(f"  and {len(reasons) - MAX_FAILURE_LINES} other reasons "
                         "(--json lists them all)")
        width = max([len("metric"), *(len(spread.name) for spread in self.spreads)])
        quantities = ("min", *PERCENTILES, "max")
        lines.append(f"{'metric':<{width}} {'n':>6} {'failed':>6} "
                     + " ".join(f"{name:>11}" for name in quantities))
        for spread in self.spreads:
            cells = [_figure(getattr(spread, name)) for name in quantities]
            lines.append(f"{spread.name:<{width}} {spread.n:>6} {spread.failed:>6} "
                         + " ".join(f"{cell:>11}" for cell in cells))
        return "\n".join(lines)


def _figure(value: float | None) -> str:
    return "-" if value is None else f"{value:.6g}"


def review_sweep(sweep_dir: str | Path) -> SweepReview:
    """The table of the sweep in `sweep_dir` and each metric's spread, in the table's
    order."""
    table = load_sweep_table(sweep_dir)
    return SweepReview(table, [metric_spread(table, name) for name in table.metrics])
