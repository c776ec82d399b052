"""One run of the plant, ticked a publish period at a time.

The node, the headless runner and re-simulation all drive the plant through this class, so
they step identically. A tick: advance the plant over the elapsed periods with the inputs
held since the previous tick, apply the events and commands that arrived since, then sample
the outputs. Observers see every tick with what it applied, which is what a recording needs
to reproduce the run exactly.
"""

from collections.abc import Callable
from dataclasses import dataclass, field

from clutch_sim.config.parameters import Params
from clutch_sim.model.plant import ClutchPlant, Sample
from clutch_sim.run.commands import CommandInputs
from clutch_sim.sim_time import time_at_step_s


@dataclass(frozen=True)
class Event:
    """A request applied at a tick. `changes` holds the parameter values of a
    "parameters" event (already validated)."""

    action: str
    changes: dict = field(default_factory=dict)


@dataclass
class Tick:
    """What one tick applied and produced."""

    time_s: float
    periods: int  # publish periods advanced to reach time_s (0 for the first tick)
    commands: list[tuple[str, float]]
    events: list[Event]
    sample: Sample


TickObserver = Callable[[Tick], None]


class Session:
    def __init__(self, params: Params, command_timeout_s: float | None = None):
        """`command_timeout_s` overrides sim.command_timeout (the headless runner feeds a
        scenario, whose inputs never go stale, with 0)."""
        self.params = params
        self._timeout_override = command_timeout_s
        self.plant = ClutchPlant(params)
        self.commands = self._new_commands()
        self.steps_per_period = round(params["sim.step_rate"] / params["sim.publish_rate"])
        self.period_s = 1.0 / params["sim.publish_rate"]
        self.observers: list[TickObserver] = []
        self.ticks = 0
        self._pending_commands: list[tuple[str, float]] = []
        self._pending_events: list[Event] = []

    def _new_commands(self) -> CommandInputs:
        timeout_s = self._timeout_override
        if timeout_s is None:
            timeout_s = self.params["sim.command_timeout"]
        return CommandInputs(self.params["plant.drive_torque"], self.params["plant.load_torque"],
                             timeout_s)

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    def next_tick_time_s(self) -> float:
        """The time the next one-period tick will sample at."""
        if self.ticks == 0:
            return self.time_s
        return time_at_step_s(self.plant.steps + self.steps_per_period,
                              self.plant.step_rate_hz)

    def receive(self, name: str, value: float) -> None:
        """A command value, applied at the next tick (non-finite values are rejected then)."""
        self._pending_commands.append((name, value))

    def request(self, event: Event) -> None:
        """An event, applied at the next tick before the commands."""
        self._pending_events.append(event)

    def fault_refusal(self) -> str:
        """Why an external fault trigger would be refused now ('' if it would fire)."""
        return self.plant.faults.refusal()

    def tick(self, periods: int = 1) -> Tick:
        """Advance `periods` publish periods (none on the very first tick), apply what is
        pending, and sample. A TableRangeError leaves the plant at its last good step."""
        periods = periods if self.ticks else 0
        self.plant.advance(periods * self.steps_per_period)
        self.ticks += 1
        events, self._pending_events = self._pending_events, []
        commands, self._pending_commands = self._pending_commands, []
        try:
            for event in events:
                self._apply(event)
            time_s = self.time_s
            for name, value in commands:
                self.commands.receive(name, value, time_s)
            self.plant.set_inputs(self.commands.inputs(time_s))
            sample = self.plant.sample()
        except Exception:
            # Nothing is lost: a later tick (after a reset) applies them and records them.
            self._pending_events = events + self._pending_events
            self._pending_commands = commands + self._pending_commands
            raise
        tick = Tick(time_s, periods, commands, events, sample)
        for observer in self.observers:
            observer(tick)
        return tick

    def _apply(self, event: Event) -> None:
        if event.action == "trigger_fault":
            self.plant.trigger_fault()
        elif event.action == "reset_fault":
            self.plant.reset_fault()
        elif event.action == "reset":
            # The initial state; simulated time goes on so clocks never run backwards.
            self.plant = ClutchPlant(self.params, start_steps=self.plant.steps)
            self.commands = self._new_commands()
        elif event.action == "parameters":
            self.params = self.params.replace(event.changes)
            self.plant.apply_live_parameters(self.params)
            self.commands.set_defaults(self.params["plant.drive_torque"],
                                       self.params["plant.load_torque"])
            if self._timeout_override is None:
                self.commands.timeout_s = self.params["sim.command_timeout"]
        else:
            raise ValueError(f"unknown event action {event.action!r}")
