"""The CSV file of a headless run: one row per publish period."""

import csv
import os
from pathlib import Path

from clutch_sim.model.plant import Sample
from clutch_sim.run.session import Tick

CSV_COLUMNS = ("time", "base_speed", "follower_speed", "slip", "clutch_torque", "normal_force",
               "temperature", "power", "heat", "locked", "engaged", "faulted", "shift_position")


def csv_row(sample: Sample) -> list[str]:
    """Full-precision text of the outputs (repr round-trips every float); booleans 0/1."""
    values = (sample.time_s, sample.base_speed_rad_s, sample.follower_speed_rad_s,
              sample.slip_rad_s, sample.clutch_torque_nm, sample.normal_force_n,
              sample.temperature_k, sample.power_w, sample.heat_j, int(sample.locked),
              int(sample.engaged), int(sample.faulted), sample.shift_position_m)
    return [repr(v) for v in values]


class CsvSink:
    """Writes to `<path>.partial` and renames to `path` only when `finish()` is called, so a
    run that fails never leaves a file that looks complete."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        # Held open across the run; closed by finish() or abandon().
        self._file = open(self.partial_path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(CSV_COLUMNS)

    def __call__(self, tick: Tick) -> None:
        self._writer.writerow(csv_row(tick.sample))

    def finish(self) -> None:
        self._file.close()
        os.replace(self.partial_path, self.path)

    def abandon(self) -> None:
        """Close after a failure, keeping the `.partial` file for inspection."""
        self._file.close()
