"""One run of a sweep, whatever engine runs it: its values, the run, its metrics, and why it
failed if it did. A run's own failure is its row's `failure`, never an exception."""

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from clutch_sim.config.parameters import ParameterError, Params
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.controller_loop import ControllerError, ControllerInLoop, make_controller
from clutch_sim.run.headless import run_scenario, scenario_params
from clutch_sim.run.impairment_run import CommandImpairments
from clutch_sim.run.scenario import Scenario, ScenarioError
from clutch_sim.run.session import Tick
from clutch_sim.sweep.metrics import RunMetrics
from clutch_sim.sweep.sampling import run_values
from clutch_sim.sweep.spec import CONTROLLER_PREFIX, SweepSpec

# start_recorder(bag_path, run_params, scenario, closed) -> an object with
# headless_observer(links) and close(), for a run with the scenario's initial state applied
# (run_params) and a controller in the loop or not (closed): the bag recorder lives with ROS's
# serialisation (msg_adapters), so the caller that wants a bag hands it in.
StartRecorder = Callable[[Path, Params, Scenario, bool], object]


@dataclass(frozen=True)
class RunResult:
    index: int
    values: dict
    metrics: dict = field(default_factory=dict)  # column -> value (None: empty cell)
    failure: str = ""  # why the run failed, '' if it did not


class RunTimeout(Exception):
    """The run used up its wall time."""


# The failure of a run whose worker died under it, the same whichever engine saw it die (the
# pool at once, Dask once its retries are spent): the table must not depend on the engine.
WORKER_DIED = "worker died running it"


def worker_error(error: BaseException) -> str:
    """The failure of a run its engine could not run or return (not the run's own)."""
    return f"worker error: {type(error).__name__}: {' '.join(str(error).split())}"


def timeout_failure(timeout_s: float) -> str:
    """The failure of a run beyond its wall time, the same whichever engine stopped it."""
    return f"timed out after {timeout_s:g} s of wall time"


def run_one(spec: SweepSpec, index: int, bag_path: str | Path | None = None, *,
            start_recorder: StartRecorder | None = None) -> RunResult:
    """Run `index` of the sweep; with `bag_path`, recorded there by `start_recorder`."""
    values = run_values(spec, index)
    nominal, scenario = spec.nominal, spec.scenario
    plant_values = {name: value for name, value in values.items()
                    if not name.startswith(CONTROLLER_PREFIX)}
    try:
        params = nominal.replace(plant_values)
        controller = controller_in_loop(spec, values, nominal, scenario)
    except Exception as error:  # values breaking the schema, a factory that raises
        return RunResult(index, values, failure=_reason(error))
    metrics = RunMetrics(params, spec.metrics)
    observers = [metrics, _deadline(spec.timeout_s)]
    recorder = links = None
    if bag_path is not None:
        try:
            run_params = scenario_params(params, scenario)
        except Exception as error:  # the run's values break the scenario's rules
            return RunResult(index, values, failure=_reason(error))
        # A bag that cannot be written is the caller's trouble (BagError, OSError), not
        # the run's: it is not a row's failure.
        recorder = start_recorder(Path(bag_path), run_params, scenario, controller is not None)
        links = CommandImpairments(run_params)  # the bag's command_dropped events
        observers.insert(0, recorder.headless_observer(links))
    try:
        run_scenario(params, scenario, *observers, controller=controller, links=links)
        return RunResult(index, values, metrics.values(stopped=False))
    except PlantStop as stop:
        return RunResult(index, values, metrics.values(stopped=True), failure=str(stop))
    except RunTimeout:
        return RunResult(index, values, failure=timeout_failure(spec.timeout_s))
    except Exception as error:  # the controller raising, a scenario the values break
        return RunResult(index, values, failure=_reason(error))
    finally:
        if recorder is not None:
            recorder.close()


def controller_params(spec: SweepSpec, values: dict[str, object]) -> dict:
    """The factory's controller_params: the nominal ones with the varied controller.* ."""
    varied = {name[len(CONTROLLER_PREFIX):]: value for name, value in values.items()
              if name.startswith(CONTROLLER_PREFIX)}
    return {**spec.controller_params, **varied}


def controller_in_loop(spec: SweepSpec, values: dict[str, object], nominal: Params,
                       scenario: Scenario) -> ControllerInLoop | None:
    """The run's controller (None for an open-loop run), made from the nominal parameters:
    a controller does not know the plant it meets."""
    if not spec.controller:
        return None
    controller = make_controller(spec.controller, nominal, controller_params(spec, values))
    return ControllerInLoop(controller, spec.controller, nominal, scenario)


def _deadline(timeout_s: float) -> Callable[[Tick], None]:
    """A tick observer that raises RunTimeout once the run has taken `timeout_s` of wall
    time: checked between ticks, so it stops a run in a thread as well as in a process."""
    deadline = time.monotonic() + timeout_s

    def check(_tick: Tick) -> None:
        if time.monotonic() > deadline:
            raise RunTimeout

    return check


def _reason(error: Exception) -> str:
    """One line: a ParameterError, ScenarioError or ControllerError says it all, anything
    else with its type."""
    text = " ".join(str(error).split())
    if isinstance(error, (ParameterError, ScenarioError, ControllerError)):
        return text
    return f"{type(error).__name__}: {text}" if text else type(error).__name__
