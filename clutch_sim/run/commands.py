"""The latest command of each input, with rejection of non-finite values and timeouts."""

import math
from dataclasses import dataclass, field

from clutch_sim.model.plant import Inputs

FORCE_COMMANDS = ("normal_force", "shift_force")
TORQUE_COMMANDS = ("drive_torque", "load_torque")
COMMAND_NAMES = FORCE_COMMANDS + TORQUE_COMMANDS  # in the order of Inputs' fields


@dataclass
class CommandHealth:
    """Counts for diagnostics: rejected (non-finite) values and timeouts per command."""

    rejected: dict[str, int] = field(default_factory=dict)
    timeouts: dict[str, int] = field(default_factory=dict)
    timed_out_now: set[str] = field(default_factory=set)


class CommandInputs:
    """Holds the last good value of each command and when it arrived (simulated time, s).

    A non-finite value is rejected and the last good value stays. With a timeout > 0, a
    force command older than the timeout falls back to zero (disengage) and a torque command
    to its parameter default; a fresh command ends the fallback.
    """

    def __init__(self, default_drive_nm: float, default_load_nm: float, timeout_s: float):
        self.defaults = {"normal_force": 0.0, "shift_force": 0.0,
                         "drive_torque": default_drive_nm, "load_torque": default_load_nm}
        self.timeout_s = timeout_s
        self._values: dict[str, float] = {}
        self._received_s: dict[str, float] = {}
        self.health = CommandHealth()
        self._unchanged: Inputs | None = None  # the last result, while no command arrives

    def set_defaults(self, drive_nm: float, load_nm: float) -> None:
        """New fallback torques (a live parameter change)."""
        self.defaults.update(drive_torque=drive_nm, load_torque=load_nm)
        self._unchanged = None

    def receive(self, name: str, value: float, now_s: float) -> bool:
        """Store a command; returns False (and counts it) when it was rejected."""
        if not math.isfinite(value):
            self.health.rejected[name] = self.health.rejected.get(name, 0) + 1
            return False
        self._values[name] = value
        self._received_s[name] = now_s
        self.health.timed_out_now.discard(name)
        self._unchanged = None
        return True

    def inputs(self, now_s: float) -> Inputs:
        """The inputs to hold from `now_s` on (the same object while nothing changed)."""
        if self._unchanged is not None and self.timeout_s == 0.0:
            return self._unchanged
        self._unchanged = Inputs(*(self._value(name, now_s) for name in COMMAND_NAMES))
        return self._unchanged

    def _value(self, name: str, now_s: float) -> float:
        if name not in self._values:
            return self.defaults[name]
        if self.timeout_s > 0.0 and now_s - self._received_s[name] > self.timeout_s:
            if name not in self.health.timed_out_now:
                self.health.timed_out_now.add(name)
                self.health.timeouts[name] = self.health.timeouts.get(name, 0) + 1
            return self.defaults[name]
        return self._values[name]
