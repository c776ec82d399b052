"""Running a scenario as fast as possible in simulated time, with the node's stepping."""

from collections.abc import Callable

from clutch_sim.parameters import Params
from clutch_sim.plant import Inputs, Sample
from clutch_sim.scenario import Scenario
from clutch_sim.stepping import PeriodStepper

# Called once per publish period with the applied inputs and the sampled outputs.
SampleSink = Callable[[Inputs, Sample], None]


def scenario_params(params: Params, scenario: Scenario) -> Params:
    """The parameters with the scenario's initial-state overrides applied (validated)."""
    return params.replace(scenario.initial_overrides) if scenario.initial_overrides else params


def run_scenario(params: Params, scenario: Scenario, sink: SampleSink) -> PeriodStepper:
    """Step through the scenario, one sample per publish period including t = 0.

    Events fire at the first publish instant at or after their time, before the inputs of
    that instant are applied. Returns the stepper at the end of the run.
    """
    stepper = PeriodStepper(scenario_params(params, scenario))
    periods = round(scenario.duration_s / stepper.period_s)
    pending = list(scenario.events)
    default_drive = stepper.params["plant.drive_torque"]
    default_load = stepper.params["plant.load_torque"]
    for period in range(periods + 1):
        if period:
            stepper.advance_period()
        time_s = stepper.time_s
        while pending and pending[0].time_s <= time_s + 1e-9 * stepper.period_s:
            _apply_event(stepper, pending.pop(0).action)
        inputs = scenario.inputs_at(time_s, default_drive, default_load)
        sink(inputs, stepper.apply_and_sample(inputs))
    return stepper


def _apply_event(stepper: PeriodStepper, action: str) -> None:
    if action == "trigger_fault":
        stepper.plant.trigger_fault()
    elif action == "reset_fault":
        stepper.plant.reset_fault()
