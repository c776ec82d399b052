"""Publish-period stepping shared by the headless runner and the node.

One publish period: the plant advances `steps_per_period` internal steps with the inputs
held since the previous period, then the new inputs are applied and the outputs sampled.
"""

from clutch_sim.parameters import Params
from clutch_sim.plant import ClutchPlant, Inputs, Sample


class PeriodStepper:
    """Owns a plant and advances it a publish period at a time."""

    def __init__(self, params: Params):
        self.params = params
        self.plant = ClutchPlant(params)
        self.steps_per_period = round(params["sim.step_rate"] / params["sim.publish_rate"])
        self.period_s = 1.0 / params["sim.publish_rate"]
        self.periods = 0

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    def advance_period(self) -> None:
        self.plant.advance(self.steps_per_period)
        self.periods += 1

    def apply_and_sample(self, inputs: Inputs) -> Sample:
        """Hold `inputs` from now on and return the outputs at this instant."""
        self.plant.set_inputs(inputs)
        return self.plant.sample()

    def reset(self, params: Params | None = None) -> None:
        """Back to the initial state (of `params` when given), faults cleared."""
        self.params = params or self.params
        self.plant = ClutchPlant(self.params)
        self.periods = 0
