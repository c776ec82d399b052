"""The command each actuator model takes, and the parameter that bounds it."""

from collections.abc import Mapping

PRESSURE_COMMAND = "pressure_command"  # hydraulic, Pa
POSITION_COMMAND = "position_command"  # electromechanical, m
COMMANDS = {"hydraulic": PRESSURE_COMMAND, "electromechanical": POSITION_COMMAND}
COMMAND_LIMITS = {PRESSURE_COMMAND: "actuator.hydraulic.max_pressure",
                  POSITION_COMMAND: "actuator.electromechanical.max_travel"}
COMMAND_UNITS = {PRESSURE_COMMAND: "Pa", POSITION_COMMAND: "m"}


def actuator_command(params: Mapping[str, object]) -> str:
    """The command the clutch's actuator model takes ('' for the ideal actuator, which
    takes normal_force or shift_force)."""
    return COMMANDS.get(params["actuator.model"], "")
