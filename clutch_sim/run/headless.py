"""Running a scenario as fast as possible in simulated time, with the node's stepping."""

import gc

from clutch_sim.config.parameters import Params
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.commands import accepted_commands, command_defaults
from clutch_sim.run.controller_loop import ControllerInLoop
from clutch_sim.run.impairment_run import RESET, CommandImpairments, StateImpairments, as_received
from clutch_sim.run.impairment_topics import JOINT_STATES, check_impairments
from clutch_sim.run.plant_state import PlantStateBuilder
from clutch_sim.run.scenario import (
    Scenario,
    ScenarioError,
    check_duration,
    check_effects,
    check_inputs,
    check_limits,
    pop_due_events,
)
from clutch_sim.run.session import Event, Session, Tick, TickObserver


def settle_heap() -> None:
    """Move everything loaded so far (ROS, the plant) out of the garbage collector's
    sight: a run allocates many short-lived objects, and collections that rescan the whole
    heap would otherwise cost a third of the run time (bench/simulate_record.py)."""
    gc.collect()
    gc.freeze()


def scenario_params(params: Params, scenario: Scenario) -> Params:
    """The parameters with the scenario's initial-state overrides applied (validated), once
    the scenario is checked against them: its inputs against the plant's inputs and their
    limits, its inputs and events for an effect, its duration against the bound."""
    if scenario.initial_overrides and params.driveline is not None:
        raise ScenarioError(f"{scenario.source}: initial: is not used with a driveline (the "
                            "initial speeds and locks are shafts.*.initial_speed and "
                            "clutches.*.initial.locked in the parameters)")
    check_impairments(params)  # their topics, fields and joints, by name
    params = params.replace(scenario.initial_overrides) if scenario.initial_overrides else params
    check_inputs(scenario, list(command_defaults(params)))
    check_limits(scenario, params)
    check_effects(scenario, params)
    check_duration(scenario, params["sim.publish_rate"])
    return params


def run_scenario(params: Params, scenario: Scenario, *observers: TickObserver,
                 controller: ControllerInLoop | None = None,
                 links: CommandImpairments | None = None) -> Session:
    """Step through the scenario, one tick per publish period including t = 0.

    Open loop, at each tick the scenario's inputs at that instant are the commands (sent
    only when they change: a command holds), and events fire at the first tick at or after
    their time. With a `controller` (checked against the plant and the scenario), the run is
    the triggered lockstep's: the state at t = 0 comes before any command, and each later
    tick applies the controller's commands from the previous state, with the scenario's
    inputs and events due then, before advancing a period, so they hold over it. A command
    with impairments (docs/impairments.md) is sent every period, whoever gives it, through
    its link: what the link delivers is applied when it delivers it; a controller is given
    the states as impaired (as_received), and none of a period whose joint_states dropped.
    `links`: the command impairments to run the commands through (default: new ones of the
    parameters), for an observer to read the `dropped` of the tick it is given.
    Returns the session at the end of the run; raises PlantStop, after the observers have
    seen the tick that stopped, when the plant cannot go on.
    """
    session = Session(scenario_params(params, scenario), command_timeout_s=0.0)
    session.observers.extend(observers)
    if controller is not None:
        state_of = PlantStateBuilder(session.params)
        sensed = StateImpairments(session.params)  # what the controller is given
    if links is None:
        links = CommandImpairments(session.params)  # sent every period, each period's value
    periods = round(scenario.duration_s / session.period_s)
    pending = list(scenario.events)
    # The commands the plant takes (not a clutch's normal force when an actuator model takes
    # its pressure or travel: a scenario giving it was refused above), with their defaults.
    # Closed loop, those the controller commands are its own.
    commanded = () if controller is None else controller.command_names
    defaults = {name: value for name, value in accepted_commands(session.params).items()
                if name not in commanded}
    # Closed loop the plant starts on the defaults, as a triggered node does: only a
    # scenario input that departs from its default is sent (after a reset too).
    on_start = {} if controller is None else defaults
    last_sent = dict(on_start)
    tick = session.tick() if controller is not None else None
    _check_stop(session, tick)
    for _ in range(periods + (1 if controller is None else 0)):
        # Closed loop, what applies now holds over the coming period: it is applied at the
        # current time, before the advance (Session.tick's commands_first).
        time_s = session.next_tick_time_s() if controller is None else session.time_s
        for event in pop_due_events(pending, time_s, session.period_s):
            session.request(Event(event.action))
            if event.action == RESET:  # the plant is back on its defaults: send again
                links.reset(time_s)
                last_sent = dict(on_start)
        through_links = {}
        for name, value in scenario.inputs_at(time_s, defaults).items():
            if name in links.names:
                through_links[name] = value
            elif last_sent.get(name) != value:
                session.receive(name, value)
                last_sent[name] = value
        if controller is not None:
            state = state_of.state(tick)
            if sensed:
                published = sensed.period(tick)
                state = as_received(state, published, sensed.truth(published),
                                    sensed.stamps_ns.get(JOINT_STATES),
                                    frozenset(sensed.dropped_topics))
            # A dropped joint_states reaches no controller: none answers it.
            answered = not sensed or JOINT_STATES not in sensed.dropped_topics
            for name, value in controller.commands(state) if answered else ():
                if name in links.names:
                    through_links[name] = value
                else:
                    session.receive(name, value)
        if links:
            for name, value in through_links.items():
                links.receive(name, value)
            for name, value in links.period(time_s):
                session.receive(name, value)
        tick = session.tick(commands_first=controller is not None)
        _check_stop(session, tick)
    return session


def _check_stop(session: Session, tick: Tick | None) -> None:
    if tick is not None and tick.stop:
        raise PlantStop(session.stopped_reason)
