"""What the actuator models have in common: their outputs, their phases, the wear and the
dead time their parameters set. The clutch only asks an actuator for its force."""

from typing import NamedTuple

from clutch_sim.config.parameters import Params
from clutch_sim.model.dead_time import DeadTime

RETRACTED = "retracted"  # at rest, no stroke or travel
FILLING = "filling"  # stroking (travelling) towards the kiss point, no force yet
IN_CONTACT = "in contact"  # past the kiss point: the pack is clamped


class ActuatorSample(NamedTuple):
    """An actuator's outputs at an instant (SI units). `pressure_pa` and `kiss_pressure_pa`
    are the hydraulic chamber's (0 for a servo)."""

    position_m: float  # piston stroke or servo travel
    speed_m_s: float  # its mean rate over the last step
    pressure_pa: float
    kiss_point_m: float  # where the force starts, wear included
    kiss_pressure_pa: float
    wear_m: float
    phase: str


def wear_m(params: Params, heat_j: float) -> float:
    """initial_wear + wear_per_joule x the heat the clutch has dissipated."""
    return params["actuator.initial_wear"] + params["actuator.wear_per_joule"] * heat_j


def delay_steps(params: Params, dt_s: float) -> int:
    """actuator.dead_time in whole plant steps."""
    return round(params["actuator.dead_time"] / dt_s)


class Actuator:
    """What both actuator models share: the dead time before their command, their position,
    speed and force, and the phase these make. A model adds its state and `step`."""

    def __init__(self, params: Params, dt_s: float):
        self.dt_s = dt_s
        self._delay = DeadTime(delay_steps(params, dt_s))
        self.position_m = 0.0
        self.speed_m_s = 0.0
        self.force_n = 0.0
        self.configure(params, heat_j=0.0)

    def configure(self, params: Params, heat_j: float) -> None:
        """Live values from the next step, keeping the state (a model extends it and sets
        the wear of `heat_j`)."""
        self._params = params
        self._delay.delay_steps = delay_steps(params, self.dt_s)
        self._wear_per_joule = params["actuator.wear_per_joule"]

    def give(self, command: float) -> None:
        """The command (Pa or m) from the current step on (negative reads as 0)."""
        self._delay.give(max(0.0, command))

    @property
    def phase(self) -> str:
        if self.force_n > 0.0:
            return IN_CONTACT
        return FILLING if self.position_m > 0.0 else RETRACTED
