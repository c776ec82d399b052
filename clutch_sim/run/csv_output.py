"""The CSV file of a headless run: one row per publish period."""

import csv
import itertools
import os
from pathlib import Path

import yaml

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.parameters import Params
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.model.plant import Sample
from clutch_sim.run.impairment_run import ImpairedCsv, StateImpairments
from clutch_sim.run.session import Tick
from clutch_sim.run.signals import ACTUATOR_SIGNALS, actuator_signals

# A clutch's columns, in the order of ClutchSample's fields (SI units, K).
CLUTCH_COLUMNS = ("slip", "clutch_torque", "normal_force", "temperature", "power", "heat",
                  "locked", "engaged", "faulted", "shift_position")
CSV_COLUMNS = ("time", "base_speed", "follower_speed", *CLUTCH_COLUMNS)
# A driveline's shaft and spring columns: ShaftSample's fields without the effort,
# SpringSample's fields (J for the energies dissipated since the start).
SHAFT_COLUMNS = ("angle", "speed", "dissipated")
SPRING_COLUMNS = ("torque", "twist", "dissipated")
CLUTCH_DRAG_COLUMN = "drag_dissipated"  # after a driveline clutch's CLUTCH_COLUMNS


def csv_columns(params: Params) -> tuple[str, ...]:
    """The single clutch's columns, or a driveline's: time, each shaft's angle, speed and
    dissipated energy, each clutch's outputs and drag dissipated, then its actuator model's
    signals, then each spring's torque, twist and dissipated energy (all as listed)."""
    driveline = params.driveline
    if driveline is None:
        return CSV_COLUMNS + actuator_signals(params)
    return ("time",
            *(f"{s.name}.{column}" for s in driveline.shafts for column in SHAFT_COLUMNS),
            *(f"{c.name}.{column}" for c in driveline.clutches
              for column in (*CLUTCH_COLUMNS, CLUTCH_DRAG_COLUMN, *actuator_signals(c.params))),
            *(f"{s.name}.{column}" for s in driveline.springs for column in SPRING_COLUMNS))


class CsvRows:
    """Rows of one plant's columns (csv_columns)."""

    def __init__(self, params: Params):
        # Each clutch's actuator model fields, in its columns' order (none: no columns).
        self._actuator_fields = [[ACTUATOR_SIGNALS[name] for name in actuator_signals(clutch)]
                                 for _, clutch in clutch_prefixes(params)]

    def row(self, sample: Sample | DrivelineSample, actuators: tuple = ()) -> list[str]:
        """Full-precision text of the outputs (repr round-trips every float); booleans 0/1.
        `actuators`: each clutch's ActuatorSample, as a Tick has them."""
        if isinstance(sample, DrivelineSample):
            clutches = [(*clutch, drag_j) for clutch, drag_j in zip(
                sample.clutches, sample.clutch_drag_dissipated_j, strict=True)]
            values = [sample.time_s, *itertools.chain(*(
                (s.angle_rad, s.speed_rad_s, s.dissipated_j) for s in sample.shafts))]
            springs = sample.springs  # SPRING_COLUMNS are its fields in order
        else:
            clutches, springs = (sample[-len(CLUTCH_COLUMNS):],), ()
            values = [sample.time_s, sample.base_speed_rad_s, sample.follower_speed_rad_s]
        for k, (clutch, fields) in enumerate(zip(clutches, self._actuator_fields, strict=True)):
            values += clutch
            if fields:
                values += [getattr(actuators[k], field) for field in fields]
        values += itertools.chain(*springs)
        return [repr(int(v)) if isinstance(v, bool) else repr(v) for v in values]


class CsvSink:
    """Writes to `<path>.partial` and renames to `path` only when `finish()` is called, so a
    run that fails never leaves a file that looks complete. With state impairments, the
    impaired columns are as published, each with its exact value beside it (ImpairedCsv)."""

    def __init__(self, path: str | Path, params: Params):
        self.path = Path(path)
        self._rows = CsvRows(params)
        self._impairments = StateImpairments(params)
        columns = csv_columns(params)
        self._impaired = ImpairedCsv(columns, self._impairments) if self._impairments else None
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        # Held open across the run; closed by finish() or abandon().
        self._file = open(self.partial_path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(columns if self._impaired is None else self._impaired.header)

    def __call__(self, tick: Tick) -> None:
        row = self._rows.row(tick.sample, tick.actuators)
        if self._impaired is not None:
            row = self._impaired.row(row, self._impairments.period(tick))
        self._writer.writerow(row)

    def finish(self) -> None:
        self._file.close()
        os.replace(self.partial_path, self.path)

    def abandon(self) -> None:
        """Close after a failure, keeping the `.partial` file for inspection."""
        self._file.close()


def write_parameters_beside(csv_path: Path, params: Params) -> Path:
    """A driveline run's parameters next to its CSV, `<name>.parameters.yaml`: the values
    as given (`parameters`) and what each clutch resolved to (`clutches`), written whole
    or not at all."""
    path = csv_path.with_name(csv_path.stem + ".parameters.yaml")
    partial = path.with_name(path.name + ".partial")
    document = {"parameters": params.to_dict(),
                "clutches": params.driveline.resolved_clutch_values()}
    partial.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    os.replace(partial, path)
    return path
