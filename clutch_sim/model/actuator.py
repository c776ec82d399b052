"""What the actuator models have in common: their outputs, their phases, the wear and the
dead time their parameters set. The clutch only asks an actuator for its force."""

from typing import NamedTuple

from clutch_sim.config.parameters import Params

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
