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
from typing import NamedTuple

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.parameters import Params
from clutch_sim.model.driveline import DrivelineSample, make_plant
from clutch_sim.model.plant import Sample
from clutch_sim.model.stop import PlantStop, StateLimitError
from clutch_sim.run.commands import (
    CommandInputs,
    command_defaults,
    command_limits,
    command_refusals,
    inputs_factory,
    state_impairment_items,
)
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC, JointCommands, joint_inputs
from clutch_sim.sim_time import time_at_step_s


@dataclass(frozen=True)
class Event:
    """A request applied at a tick. `changes` holds the parameter values of a
    "parameters" event (already validated); `clutch` names the one clutch of a driveline a
    fault request is for ('' for every clutch)."""

    action: str
    changes: dict = field(default_factory=dict)
    clutch: str = ""


class AppliedMessage(NamedTuple):
    """One arrived command message as a tick applied it: the accepted (input, value) pairs,
    and for a joint_commands message the accepted (joint, effort) and (joint, position)
    pairs they came from."""

    topic: str  # a Float64 command's own name, or JOINT_COMMANDS_TOPIC
    commands: tuple[tuple[str, float], ...]
    efforts: tuple[tuple[str, float], ...] = ()
    positions: tuple[tuple[str, float], ...] = ()


@dataclass
class Tick:
    """What one tick applied and produced."""

    time_s: float
    periods: int  # publish periods advanced to reach time_s (0 for the first tick)
    messages: list[AppliedMessage]  # in arrival order, each with something accepted
    events: list[Event]
    sample: Sample
    actuator_speeds_m_s: tuple[float, ...]  # each clutch's actuator (or shift linkage) speed
    # Each clutch's actuator model outputs (ActuatorSample, None for an ideal clutch), as
    # listed; () when no clutch has an actuator model.
    actuators: tuple = ()
    stop: str = ""  # why the plant stopped at this tick ('' if it did not stop here)
    # Rejected commands (name, value, why); a refused joint_commands message has value None.
    rejected: list[tuple[str, float | None, str]] = field(default_factory=list)
    # A tick of several periods in a session that samples every period (state impairments:
    # their delayed and held values need every period's sample): a tick of one period, with
    # nothing applied, at each period boundary it passed before its own.
    earlier_periods: tuple["Tick", ...] = ()
    # When the events and commands were applied: time_s, or with commands first (triggered)
    # the time before the advance (None: time_s).
    applied_s: float | None = None

    @property
    def commands(self) -> list[tuple[str, float]]:
        """The accepted commands, in arrival order."""
        return [command for message in self.messages for command in message.commands]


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
        # (topic, value) of a Float64 command, (JOINT_COMMANDS_TOPIC, JointCommands).
        self._pending_messages: list[tuple[str, float | JointCommands]] = []
        self._pending_events: list[Event] = []
        self.stopped_reason = ""  # why the plant stands still until a reset ('' if running)
        self._held_steps = 0  # steps of simulated time passed since the plant stopped
        # An initial state the plant cannot sample (a table out of range) is refused here.
        self.last_sample = _checked(self.plant.sample(), self.plant)
        # Only for joint_states with the actuator joints (joints.publish_actuator).
        self._with_actuators = params["joints.publish_actuator"]
        self.last_actuator_speeds_m_s = _checked_speeds(self.plant) if self._with_actuators else ()
        self._with_models = has_actuator_model(params)
        self.last_actuators = _checked_actuators(self.plant) if self._with_models else ()
        self.samples_every_period = has_state_impairments(params)

    def _new_commands(self) -> CommandInputs:
        timeout_s = self._timeout_override
        if timeout_s is None:
            timeout_s = self.params["sim.command_timeout"]
        return CommandInputs(command_defaults(self.params), timeout_s,
                             command_limits(self.params), inputs_factory(self.params),
                             command_refusals(self.params))

    @property
    def time_s(self) -> float:
        return time_at_step_s(self.plant.steps + self._held_steps, self.plant.step_rate_hz)

    def next_tick_time_s(self) -> float:
        """The time the next one-period tick will sample at."""
        return self.boundary_times_s(1)[-1]

    def boundary_times_s(self, periods: int) -> list[float]:
        """The period boundaries a tick of `periods` periods passes, its own time last (the
        first tick's: the start)."""
        if self.ticks == 0:
            return [self.time_s]
        steps = self.plant.steps + self._held_steps
        return [time_at_step_s(steps + k * self.steps_per_period, self.plant.step_rate_hz)
                for k in range(1, periods + 1)]

    def receive(self, name: str, value: float) -> None:
        """A command value, applied at the next tick (a non-finite value, or one beyond its
        limit, is rejected then)."""
        self._pending_messages.append((name, value))

    def receive_joint_commands(self, commands: JointCommands) -> None:
        """A joint_commands message as read, applied at the next tick like the commands it
        holds (a refused one is counted then)."""
        self._pending_messages.append((JOINT_COMMANDS_TOPIC, commands))

    def request(self, event: Event) -> None:
        """An event, applied at the next tick before the commands."""
        self._pending_events.append(event)

    def fault_refusal(self, clutch: str = "") -> str:
        """Why an external fault trigger (of one driveline clutch) would be refused now ('' if
        it would fire)."""
        return self.plant.fault_refusal(clutch) if clutch else self.plant.fault_refusal()

    def tick(self, periods: int = 1, commands_first: bool = False) -> Tick:
        """Advance `periods` publish periods (none on the very first tick), apply what is
        pending, and sample; a stopped session only lets the time run on. With
        `commands_first`, what is pending is applied before the advance instead, so the
        plant holds it over these periods (the triggered lockstep mode)."""
        periods = periods if self.ticks else 0
        was_stopped = bool(self.stopped_reason)
        applied_s = self.time_s if commands_first else None
        applied = self._apply_pending() if commands_first else None
        if commands_first:
            self._hold_inputs()  # over the advance
        earlier = ()
        if periods > 1 and self.samples_every_period:
            earlier = tuple(self._advance_period() for _ in range(periods - 1))
            periods_left = 1
        else:
            periods_left = periods
        self._advance(periods_left * self.steps_per_period)
        self.ticks += 1
        events, messages, rejected = applied or self._apply_pending()
        self._hold_inputs(sample=True)
        time_s = self.time_s
        sample = self._stamped_sample()
        stop = self.stopped_reason if self.stopped_reason and not was_stopped else ""
        tick = Tick(time_s, periods, messages, events, sample, self.last_actuator_speeds_m_s,
                    self.last_actuators, stop, rejected, earlier, applied_s)
        for observer in self.observers:
            observer(tick)
        return tick

    def _advance_period(self) -> Tick:
        """One period on with the inputs held, sampled at its end (nothing applied)."""
        self._advance(self.steps_per_period)
        if not self.stopped_reason:
            try:
                self._sample()
            except PlantStop as error:
                self._stop(error)
        return Tick(self.time_s, 1, [], [], self._stamped_sample(),
                    self.last_actuator_speeds_m_s, self.last_actuators)

    def _stamped_sample(self) -> Sample | DrivelineSample:
        """The sample of now: a stopped plant's last finite state, stamped with the time."""
        if self.stopped_reason:
            return self.last_sample._replace(time_s=self.time_s)
        return self.last_sample

    def _hold_inputs(self, sample: bool = False) -> None:
        """The inputs of the commands now held by the plant from now on, and with `sample`
        its outputs sampled (unless the plant stands still, or stops on it)."""
        if self.stopped_reason:
            return
        try:
            self.plant.set_inputs(self.commands.inputs(self.time_s))
            if sample:
                self._sample()
        except PlantStop as error:
            self._stop(error)

    def _sample(self) -> None:
        """The plant's outputs now, checked finite (StateLimitError names one that is not)."""
        self.last_sample = _checked(self.plant.sample(), self.plant)
        if self._with_actuators:
            self.last_actuator_speeds_m_s = _checked_speeds(self.plant)
        if self._with_models:
            self.last_actuators = _checked_actuators(self.plant)

    def _apply_pending(self) -> tuple[list[Event], list[AppliedMessage], list[tuple]]:
        """Apply the pending events, then the commands in arrival order, at the current
        time; returns what was applied and the rejected commands."""
        events, self._pending_events = self._pending_events, []
        arrived, self._pending_messages = self._pending_messages, []
        for event in events:
            self._apply(event)
        time_s = self.time_s
        messages, rejected = [], []
        for topic, payload in arrived:
            if topic != JOINT_COMMANDS_TOPIC:
                if self._accepted(topic, payload, time_s, rejected):
                    messages.append(AppliedMessage(topic, ((topic, payload),)))
            elif payload.refusal:
                self.commands.refuse(topic, payload.refusal)
                rejected.append((topic, None, payload.refusal))
            else:
                pairs = zip(joint_inputs(self.params, self.plant, payload.values),
                            payload.values, strict=True)
                accepted = [(command, value) for command, value in pairs
                            if self._accepted(*command, time_s, rejected)]
                if accepted:
                    commands, values = zip(*accepted, strict=True)
                    positioned = {joint for joint, _ in payload.positions}
                    messages.append(AppliedMessage(
                        topic, commands,
                        tuple(value for value in values if value[0] not in positioned),
                        tuple(value for value in values if value[0] in positioned)))
        return events, messages, rejected

    def _accepted(self, name: str, value: float, time_s: float, rejected: list) -> bool:
        """Whether the command is taken (else its refusal joins `rejected`)."""
        refusal = self.commands.receive(name, value, time_s)
        if refusal:
            rejected.append((name, value, refusal))
        return not refusal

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
            self.commands.refusals = command_refusals(self.params)
        else:
            raise ValueError(f"unknown event action {event.action!r}")


def has_state_impairments(params: Params) -> bool:
    """Whether an impairment acts on a state topic (not on a command the plant takes)."""
    return bool(state_impairment_items(params))


def has_actuator_model(params: Params) -> bool:
    """Whether any clutch of the plant has an actuator model (not the ideal actuator)."""
    return any(clutch["actuator.model"] != "ideal" for _, clutch in clutch_prefixes(params))


def _checked_actuators(plant) -> tuple:
    """The plant's actuator samples, or StateLimitError naming one that is not finite."""
    samples = plant.actuator_samples()
    for index, sample in enumerate(samples):
        if sample is not None and not all(map(math.isfinite, sample[:-1])):
            name, value = next((n, v) for n, v in zip(sample._fields, sample[:-1], strict=False)
                               if not math.isfinite(v))
            raise StateLimitError(f"output actuator {name} of clutch {index} is {value}")
    return samples


def _checked_speeds(plant) -> tuple[float, ...]:
    speeds = plant.actuator_speeds_m_s()
    if all(map(math.isfinite, speeds)):
        return speeds
    bad = next(speed for speed in speeds if not math.isfinite(speed))
    raise StateLimitError(f"output shift linkage speed is {bad}")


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
                and all(all(map(math.isfinite, clutch)) for clutch in sample.clutches)
                and all(map(math.isfinite, sample.clutch_drag_dissipated_j))
                and all(all(map(math.isfinite, spring)) for spring in sample.springs)):
            return sample
        named = sample.named_values(plant.shaft_names, plant.clutch_names, plant.spring_names)
    name, value = next((n, v) for n, v in named if not math.isfinite(v))
    raise StateLimitError(f"output {name} is {value}")
