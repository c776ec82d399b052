"""Engagement through an electromechanical actuator: travel to just short of the kiss point,
approach it, then the slip profile through the force curve.

A travel servo (a dead time, a lag, a top speed) presses the clutch through a cushion spring
whose force curve starts at the kiss point; wear moves the kiss point out. The controller
works through its own model of that (servo_model: the servo and the curve of a new clutch,
and the wear it has learnt), from the engagement request on (its first measurement, time 0):

1. fill     travel at once to `approach_gap_m` short of the kiss point estimate (the servo
            gets there at its top speed);
2. approach from there at `approach_speed_m_s`, timed for the model to reach the kiss
            point at `fill_time_s`: each command is where the travel should be when it
            takes effect, plus the servo's lag times the speed (the lag's following error);
3. torque   the force law of engagement.EngagementController, each force F commanded as
            the travel x = x_kiss + f^-1(F) of the estimate's curve; its feedforward looks
            further ahead by the dead time and the servo's lag. At the lock (or the
            profile's end) it ramps to the holding force and stays there;
4. learn    the wear whose model gives the first torque when it was measured
            (kiss_point.learn_wear).

An approach at a finite speed makes the first torque's time show the kiss point: a wear
estimate off by d moves it by d / approach_speed_m_s (0.5 mm: 50 ms at 10 mm/s).
"""

from dataclasses import dataclass, replace

from clutch_sim.control.actuator_engagement import (
    ACTUATOR_FORCE_SETTINGS,
    FILL,
    HOLD,
    ActuatorEngagements,
)
from clutch_sim.control.engagement import EngagementController, EngagementSettings
from clutch_sim.control.kiss_point import EngagementRecord, LearningSettings, Lesson, learn_wear
from clutch_sim.control.servo_model import ServoEstimate, ServoModel, ServoModelSettings
from clutch_sim.control.settings_checks import check_settings


@dataclass(frozen=True)
class ApproachSettings:
    """The travel to the kiss point and the calibration the controller starts from."""

    fill_time_s: float = 0.1  # from the engagement request to the planned kiss
    approach_gap_m: float = 0.0002
    approach_speed_m_s: float = 0.01
    max_travel_m: float = 0.006  # the plant's actuator.electromechanical.max_travel
    wear_m: float = 0.0  # the initial estimate: a new clutch

    def __post_init__(self):
        check_settings(self, ("fill_time_s", "approach_speed_m_s", "max_travel_m"))


@dataclass(frozen=True)
class ApproachPlan:
    """Hold `gap_start_m` until the travel is to start its approach at `approach_start_s`
    (when the command takes effect), then approach `kiss_point_m`, reached at kiss_time_s."""

    gap_start_m: float
    approach_start_s: float
    kiss_point_m: float
    speed_m_s: float
    kiss_time_s: float


class ElectromechanicalEngagementController(ActuatorEngagements):
    """Engagements through an electromechanical actuator (the module's docstring): travel
    commands, m."""

    def __init__(self, force: EngagementSettings | None = None,
                 approach: ApproachSettings | None = None,
                 model: ServoModelSettings | None = None,
                 learning: LearningSettings | None = None):
        self.approach_settings = approach or ApproachSettings()
        self.model_settings = model or ServoModelSettings()
        self.max_command = self.approach_settings.max_travel_m
        super().__init__(force or ACTUATOR_FORCE_SETTINGS, learning,
                         ServoEstimate(self.approach_settings.wear_m))
        model = self.model_settings
        # A command takes effect after the latency and the dead time.
        self._delay_s = model.command_latency_s + model.dead_time_s
        # The feedforward looks ahead by the dead time and the servo's lag besides.
        self._torque_settings = replace(
            self.force_settings, feedforward_lead_s=self.force_settings.feedforward_lead_s
            + model.dead_time_s + model.servo_time_constant_s)

    def _model(self) -> ServoModel:
        return ServoModel(self.model_settings, self.estimate)

    def _plan(self) -> ApproachPlan:
        settings = self.approach_settings
        kiss_m = self._model().kiss_point_m
        gap_m = min(settings.approach_gap_m, kiss_m)
        approach_s = settings.fill_time_s - gap_m / settings.approach_speed_m_s
        return ApproachPlan(kiss_m - gap_m, approach_s, kiss_m, settings.approach_speed_m_s,
                            settings.fill_time_s)

    def _fill_command(self, clock_s: float) -> tuple[float, str]:
        plan = self.plan
        effect_s = clock_s + self._delay_s  # when this command reaches the servo
        if effect_s < plan.approach_start_s:
            return plan.gap_start_m, FILL
        # Where the travel should be then, plus the lag's following error of the ramp.
        travel_m = plan.kiss_point_m + plan.speed_m_s * (effect_s - plan.kiss_time_s)
        return travel_m + self.model_settings.servo_time_constant_s * plan.speed_m_s, HOLD

    def _command_for_force(self, force_n: float) -> float:
        return self._model().travel_for_force_m(force_n)

    def _torque_law(self) -> EngagementController:
        return EngagementController(self._torque_settings)

    def _lesson(self, record: EngagementRecord) -> Lesson:
        return learn_wear(record, self.model_settings, self.estimate, self.learning_settings,
                          self.force_settings)

    def plan_text(self) -> str:
        plan = self.plan
        return (f"travel to {plan.gap_start_m * 1e3:.4g} mm, approach at "
                f"{plan.speed_m_s * 1e3:.4g} mm/s to the kiss point at "
                f"{plan.kiss_point_m * 1e3:.4g} mm at {plan.kiss_time_s * 1e3:.4g} ms "
                f"({self.estimate_text(self.estimate)})")

    def estimate_text(self, estimate: ServoEstimate) -> str:
        return f"wear {estimate.wear_m * 1e3:.4g} mm"
