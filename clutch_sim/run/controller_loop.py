"""A controller in the loop without ROS: the interface, loading one by MODULE:FACTORY, and
the checks a run makes of it.

A controller is any object with

- `command_names`: the plant inputs it commands (`normal_force`, a driveline's
  `c1/normal_force`, an actuator's `pressure_command`, ...), fixed for the run;
- `commands(state) -> {name: value}`: given each published state (a
  clutch_sim.run.plant_state.PlantState, the values the test kit decodes from the node's
  messages: stamps in integer nanoseconds, temperatures as published), the commands to
  send, any subset of `command_names` (one not sent holds its last value).

The command computed from the state at t_n is held over [t_n, t_(n+1)): the triggered
lockstep's timeline, where a controller answers each joint_states with the command that
advances the plant (docs/node.md). A factory is called as `factory(params,
controller_params)` with the run's nominal parameters and the controller's own settings.
"""

import importlib
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Protocol

from clutch_sim.config.parameters import Params
from clutch_sim.run.commands import accepted_commands
from clutch_sim.run.plant_state import PlantState
from clutch_sim.run.scenario import Scenario, ScenarioError


class Controller(Protocol):
    command_names: Sequence[str]

    def commands(self, state: PlantState) -> Mapping[str, float]: ...


ControllerFactory = Callable[[Params, Mapping[str, object]], Controller]


class ControllerError(ValueError):
    """A controller that cannot be loaded, does not fit the plant, or fails in a tick: the
    message names it and what went wrong, in one line."""


def load_controller(reference: str) -> ControllerFactory:
    """The factory named by 'MODULE:FACTORY' (the module importable from sys.path, so on
    PYTHONPATH or installed)."""
    module_name, colon, factory_name = reference.partition(":")
    if not colon or not module_name or not factory_name:
        raise ControllerError(f"controller {reference!r}: must be MODULE:FACTORY")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ControllerError(f"controller {reference}: cannot import {module_name} ({error}):"
                              " put its directory on PYTHONPATH or install it") from None
    factory = getattr(module, factory_name, None)
    if not callable(factory):
        raise ControllerError(f"controller {reference}: {module_name} has no callable "
                              f"{factory_name}")
    return factory


def make_controller(reference: str, params: Params,
                    controller_params: Mapping[str, object]) -> Controller:
    """The factory's controller for the nominal `params`; ControllerError if the factory
    raises or returns no controller."""
    factory = load_controller(reference)
    try:
        controller = factory(params, dict(controller_params))
    except Exception as error:
        raise ControllerError(f"controller {reference}: the factory raised "
                              f"{_described(error)}") from error
    names = getattr(controller, "command_names", None)
    if not callable(getattr(controller, "commands", None)) or names is None \
            or isinstance(names, str) or not all(isinstance(n, str) for n in names):
        raise ControllerError(f"controller {reference}: the factory returned "
                              f"{type(controller).__name__}, not a controller (command_names, "
                              "a list of input names, and commands(state))")
    return controller


class ControllerInLoop:
    """A controller checked against the run's plant and scenario, asked once per tick."""

    def __init__(self, controller: Controller, reference: str, params: Params,
                 scenario: Scenario):
        self.controller, self.reference = controller, reference
        self.command_names = tuple(controller.command_names)
        takes = list(accepted_commands(params))
        for name in self.command_names:
            if name not in takes:
                raise ControllerError(f"controller {reference} commands {name!r}, which this "
                                      f"plant does not take (it takes {', '.join(takes)})")
        for name in scenario.profiles:
            if name in self.command_names:
                raise ScenarioError(f"{scenario.source}: inputs: {name}: the controller "
                                    f"{reference} commands it")

    def commands(self, state: PlantState) -> list[tuple[str, float]]:
        """The controller's commands answering `state`, each a finite or non-finite float
        (the session rejects what is not finite or beyond its limits, as the node would)."""
        try:
            answer = self.controller.commands(state)
            pairs = list(answer.items())
        except Exception as error:
            raise ControllerError(f"controller {self.reference} raised at t = "
                                  f"{state.time_s:.6g} s: {_described(error)}") from error
        for name, value in pairs:
            if name not in self.command_names:
                raise ControllerError(f"controller {self.reference} sent {name!r} at t = "
                                      f"{state.time_s:.6g} s, not one of its command_names "
                                      f"({', '.join(self.command_names)})")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ControllerError(f"controller {self.reference} sent {name} = {value!r} "
                                      f"at t = {state.time_s:.6g} s: not a number")
        return [(name, float(value)) for name, value in pairs]


def _described(error: Exception) -> str:
    """'Type: message (file:line)', the line the user's code raised in (the file's name
    alone: a sweep's table must not depend on where a host installed the module)."""
    text = " ".join(str(error).split())
    frames = traceback.extract_tb(error.__traceback__)
    where = f" ({Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(error).__name__}{': ' + text if text else ''}{where}"
