"""What the review figure draws of one recorded run: its decimated signals, the summary of
each clutch and the instants to mark. Filled while the run is read, so the figure never
holds every sample of a long run."""

from collections.abc import Sequence
from dataclasses import dataclass

from clutch_sim.analysis.decimate import MinMaxDecimator
from clutch_sim.analysis.summary import RunSummary
from clutch_sim.config.parameters import Params


@dataclass
class ActuatorMarks:
    """One clutch's actuator model and the instants its panel marks."""

    clutch: str  # '' for the single clutch, else the driveline clutch's name
    model: str  # 'hydraulic' or 'electromechanical'
    command_name: str  # 'pressure_command' (Pa) or 'position_command' (m)
    fill_ends_s: list[float]  # where the actuator reaches the kiss point (contact)
    first_torques_s: list[float]  # where the clutch then starts to transmit torque


@dataclass
class FigureRun:
    """One run as the figure draws it."""

    label: str  # the bag directory's name (Path(bag).name), used in legends
    params: Params  # params.driveline is None for a single clutch
    # Signals named as clutch_sim.run.signals.signal_names(params) gives (booleans as
    # 0.0/1.0), plus per clutch with an actuator model f"{prefix}command", the command held
    # (prefix '' or '<clutch>/').
    series: MinMaxDecimator
    summaries: dict[str, RunSummary]  # by clutch name, '' for the single clutch
    actuators: list[ActuatorMarks]
    events_s: Sequence[tuple[float, str]] = ()  # recorded requests (time, action): reset, ...
