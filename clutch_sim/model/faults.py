"""Fault triggering: when the clutch becomes faulted, and what it then does."""

from clutch_sim.config.parameters import Params

CANNOT_TRANSMIT_POWER = "cannot_transmit_power"
CANNOT_UNLOCK = "cannot_unlock"


class FaultMonitor:
    """Tracks whether the fault is active. A fault persists until `reset_fault()`.

    Triggers fire once on an edge: `time` when simulated time reaches faults.trigger_time;
    `temperature` when the clutch rises above faults.trigger_temperature (it re-arms once the
    clutch has cooled back to the limit); `external` only through `trigger()`, which every
    enabled fault accepts whatever its automatic trigger.
    """

    def __init__(self, params: Params, start_time_s: float = 0.0):
        """`start_time_s` > 0 for a plant reset while time goes on: a time trigger already
        passed stays spent."""
        self.enabled = params["faults.enabled"]
        self.behavior = params["faults.behavior"]
        self._trigger = params["faults.trigger"]
        self._trigger_time_s = params["faults.trigger_time"]
        self._trigger_temperature_k = params["faults.trigger_temperature"]
        # Whether update() has anything to watch; the plant skips it otherwise.
        self.automatic = self.enabled and self._trigger != "external"
        self._armed = (self._trigger != "time" or start_time_s == 0.0
                       or start_time_s < self._trigger_time_s)
        self.fired_at_s: list[float] = []
        self._set_active(False)

    def _set_active(self, active: bool) -> None:
        # Plain attributes, not properties: the plant reads them on every step.
        self.active = active
        self.blocks_power = active and self.behavior == CANNOT_TRANSMIT_POWER
        self.blocks_unlock = active and self.behavior == CANNOT_UNLOCK

    def update(self, time_s: float, temperature_k: float) -> None:
        """Fire an automatic trigger whose condition holds at this instant."""
        if not self.automatic:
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

    def refusal(self) -> str:
        """Why an external trigger would be refused now, or '' if it would fire."""
        if not self.enabled:
            return "faults.enabled is false: no fault is modelled"
        if self.active:
            return "the fault is already active"
        return ""

    def trigger(self, time_s: float) -> str:
        """External trigger. Returns '' on success, else why it was refused."""
        refusal = self.refusal()
        if not refusal:
            self._fire(time_s)
        return refusal

    def reset_fault(self) -> None:
        self._set_active(False)

    def _fire(self, time_s: float) -> None:
        self._set_active(True)
        self.fired_at_s.append(time_s)
