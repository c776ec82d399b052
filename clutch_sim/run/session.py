"""One run of the plant, ticked a publish period at a time.

The node, the headless runner and re-simulation all drive the plant through this class, so
they step identically. A tick: advance the plant over the elapsed periods with the inputs
held since the previous tick, apply the events and commands that arrived since, then sample
the outputs. Observers see every tick with what it applied, which is what a recording needs
to reproduce the run exactly.

When the plant cannot go on (a state beyond its limits, a table queried out of range) the
session stops: the plant stands still, the session holds its last finite sample while
simulated time runs on, and a reset brings it back. Nothing non-finite is ever sampled.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from clutch_sim.config.parameters import Params
from clutch_sim.model.driveline import DrivelineSample, make_plant
from clutch_sim.model.plant import Sample
from clutch_sim.model.stop import PlantStop, StateLimitError
from clutch_sim.run.commands import (
    CommandInputs,
    command_defaults,
    command_limits,
    inputs_factory,
)
from clutch_sim.sim_time import time_at_step_s


@dataclass(frozen=True)
class Event:
    """A request applied at a tick. `changes` holds the parameter values of a
    "parameters" event (already validated); `clutch` names the one clutch of a driveline a
    fault request is for ('' for every clutch)."""

    action: str
    changes: dict = field(default_factory=dict)
    clutch: str = ""


@dataclass
class Tick:
    """What one tick applied and produced."""

    time_s: float
    periods: int  # publish periods advanced to reach time_s (0 for the first tick)
    commands: list[tuple[str, float]]  # the accepted ones, in arrival order
    events: list[Event]
    sample: Sample
    stop: str = ""  # why the plant stopped at this tick ('' if it did not stop here)
    rejected: list[tuple[str, float, str]] = field(default_factory=list)  # name, value, why


TickObserver = Callable[[Tick], None]


class Session:
    def __init__(self, params: Params, command_timeout_s: float | None = None):
        """`command_timeout_s` overrides sim.command_timeout (the headless runner feeds a
        scenario, whose inputs never go stale, with 0)."""
        self.params = params
        self._timeout_override = command_timeout_s
        self.plant = make_plant(params)
        self.commands = self._new_commands()
        self.steps_per_period = round(params["sim.step_rate"] / params["sim.publish_rate"])
        self.period_s = 1.0 / params["sim.publish_rate"]
        self.observers: list[TickObserver] = []
        self.ticks = 0
        self._pending_commands: list[tuple[str, float]] = []
        self._pending_events: list[Event] = []
        self.stopped_reason = ""  # why the plant stands still until a reset ('' if running)
        self._held_steps = 0  # steps of simulated time passed since the plant stopped
        # An initial state the plant cannot sample (a table out of range) is refused here.
        self.last_sample = _checked(self.plant.sample(), self.plant)

    def _new_commands(self) -> CommandInputs:
        timeout_s = self._timeout_override
        if timeout_s is None:
            timeout_s = self.params["sim.command_timeout"]
        return CommandInputs(command_defaults(self.params), timeout_s,
                             command_limits(self.params), inputs_factory(self.params))

    @property
    def time_s(self) -> float:
        return time_at_step_s(self.plant.steps + self._held_steps, self.plant.step_rate_hz)

    def next_tick_time_s(self) -> float:
        """The time the next one-period tick will sample at."""
        if self.ticks == 0:
            return self.time_s
        return time_at_step_s(self.plant.steps + self._held_steps + self.steps_per_period,
                              self.plant.step_rate_hz)

    def receive(self, name: str, value: float) -> None:
        """A command value, applied at the next tick (a non-finite value, or one beyond its
        limit, is rejected then)."""
        self._pending_commands.append((name, value))

    def request(self, event: Event) -> None:
        """An event, applied at the next tick before the commands."""
        self._pending_events.append(event)

    def fault_refusal(self, clutch: str = "") -> str:
        """Why an external fault trigger (of one driveline clutch) would be refused now ('' if
        it would fire)."""
        return self.plant.fault_refusal(clutch) if clutch else self.plant.fault_refusal()

    def tick(self, periods: int = 1) -> Tick:
        """Advance `periods` publish periods (none on the very first tick), apply what is
        pending, and sample; a stopped session only lets the time run on."""
        periods = periods if self.ticks else 0
        was_stopped = bool(self.stopped_reason)
        self._advance(periods * self.steps_per_period)
        self.ticks += 1
        events, self._pending_events = self._pending_events, []
        commands, self._pending_commands = self._pending_commands, []
        for event in events:
            self._apply(event)
        time_s = self.time_s
        accepted, rejected = [], []
        for name, value in commands:
            refusal = self.commands.receive(name, value, time_s)
            if refusal:
                rejected.append((name, value, refusal))
            else:
                accepted.append((name, value))
        inputs = self.commands.inputs(time_s)
        if not self.stopped_reason:
            try:
                self.plant.set_inputs(inputs)
                self.last_sample = _checked(self.plant.sample(), self.plant)
            except PlantStop as error:
                self._stop(error)
        sample = self.last_sample
        if self.stopped_reason:
            sample = sample._replace(time_s=time_s)  # the last finite state, stamped now
        stop = self.stopped_reason if self.stopped_reason and not was_stopped else ""
        tick = Tick(time_s, periods, accepted, events, sample, stop, rejected)
        for observer in self.observers:
            observer(tick)
        return tick

    def _advance(self, steps: int) -> None:
        if self.stopped_reason:
            self._held_steps += steps
            return
        target_steps = self.plant.steps + steps
        try:
            self.plant.advance(steps)
        except PlantStop as error:
            self._held_steps = target_steps - self.plant.steps  # the rest of the tick
            self._stop(error)

    def _stop(self, error: PlantStop) -> None:
        self.stopped_reason = f"plant stopped at t = {self.plant.time_s:.4f} s: {error}"

    def _apply(self, event: Event) -> None:
        if event.action == "trigger_fault":
            self.plant.trigger_fault(event.clutch) if event.clutch else self.plant.trigger_fault()
        elif event.action == "reset_fault":
            self.plant.reset_fault(event.clutch) if event.clutch else self.plant.reset_fault()
        elif event.action == "reset":
            # The initial state; simulated time goes on so clocks never run backwards.
            self.plant = make_plant(self.params,
                                    start_steps=self.plant.steps + self._held_steps)
            self.commands = self._new_commands()
            self.stopped_reason, self._held_steps = "", 0
        elif event.action == "parameters":
            self.params = self.params.replace(event.changes)
            self.plant.apply_live_parameters(self.params)
            self.commands.set_defaults(command_defaults(self.params))
            if self._timeout_override is None:
                self.commands.timeout_s = self.params["sim.command_timeout"]
            self.commands.limits = command_limits(self.params)
        else:
            raise ValueError(f"unknown event action {event.action!r}")


def _checked(sample: Sample | DrivelineSample, plant) -> Sample | DrivelineSample:
    """`sample` of `plant`, or StateLimitError naming the first output that is not
    finite."""
    if isinstance(sample, Sample):
        if all(map(math.isfinite, sample)):  # every tick: the names only when one is not
            return sample
        named = zip(Sample._fields, sample, strict=True)
    else:
        if (math.isfinite(sample.time_s)
                and all(all(map(math.isfinite, shaft)) for shaft in sample.shafts)
                and all(all(map(math.isfinite, clutch)) for clutch in sample.clutches)):
            return sample
        named = sample.named_values(plant.shaft_names, plant.clutch_names)
    name, value = next((n, v) for n, v in named if not math.isfinite(v))
    raise StateLimitError(f"output {name} is {value}")
