"""Fault triggering: when the clutch becomes faulted, and what it then does."""

from clutch_sim.parameters import Params

CANNOT_TRANSMIT_POWER = "cannot_transmit_power"
CANNOT_UNLOCK = "cannot_unlock"


class FaultMonitor:
    """Tracks whether the fault is active. A fault persists until `reset_fault()`.

    Triggers fire once on an edge: `time` when simulated time reaches faults.trigger_time;
    `temperature` when the clutch rises above faults.trigger_temperature (it re-arms once the
    clutch has cooled back to the limit); `external` only through `trigger()`, which every
    enabled fault accepts whatever its automatic trigger.
    """

    def __init__(self, params: Params):
        self.enabled = params["faults.enabled"]
        self.behavior = params["faults.behavior"]
        self._trigger = params["faults.trigger"]
        self._trigger_time_s = params["faults.trigger_time"]
        self._trigger_temperature_k = params["faults.trigger_temperature"]
        self._armed = True
        self.active = False
        self.fired_at_s: list[float] = []

    def update(self, time_s: float, temperature_k: float) -> None:
        """Fire an automatic trigger whose condition holds at this instant."""
        if not self.enabled:
            return
        if self._trigger == "time":
            if self._armed and time_s >= self._trigger_time_s:
                self._armed = False
                self._fire(time_s)
        elif self._trigger == "temperature":
            if temperature_k <= self._trigger_temperature_k:
                self._armed = True
            elif self._armed:
                self._armed = False
                self._fire(time_s)

    def trigger(self, time_s: float) -> str:
        """External trigger. Returns '' on success, else why it was refused."""
        if not self.enabled:
            return "faults.enabled is false: no fault is modelled"
        if self.active:
            return "the fault is already active"
        self._fire(time_s)
        return ""

    def reset_fault(self) -> None:
        self.active = False

    def _fire(self, time_s: float) -> None:
        self.active = True
        self.fired_at_s.append(time_s)

    @property
    def blocks_power(self) -> bool:
        return self.active and self.behavior == CANNOT_TRANSMIT_POWER

    @property
    def blocks_unlock(self) -> bool:
        return self.active and self.behavior == CANNOT_UNLOCK
