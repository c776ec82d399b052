"""One cone clutch's own physics: normal force, friction torques, heat, linkage and faults.

The shafts it joins are the plant's business: the single-clutch plant (`plant.py`) and the
driveline (`driveline.py`) both build on this, so every clutch behaves the same in either.
"""

from typing import NamedTuple

from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.parameters import Params
from clutch_sim.model.electromechanical_actuator import ElectromechanicalActuator
from clutch_sim.model.faults import FaultMonitor
from clutch_sim.model.friction import coefficient_function
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.hydraulic_actuator import HydraulicActuator
from clutch_sim.model.linkage import ShiftLinkage

ACTUATOR_MODELS = {"hydraulic": HydraulicActuator, "electromechanical": ElectromechanicalActuator}


class ClutchSample(NamedTuple):
    """One clutch's outputs at an instant (SI units, temperature in K)."""

    slip_rad_s: float
    clutch_torque_nm: float
    normal_force_n: float
    temperature_k: float
    power_w: float
    heat_j: float
    locked: bool
    engaged: bool
    faulted: bool
    shift_position_m: float


class ConeClutch:
    """State of one clutch (locked flag, temperature, heat, linkage, faults) and the derived
    constants of its parameters. Not thread safe."""

    def __init__(self, params: Params, dt_s: float, start_time_s: float = 0.0):
        """`dt_s`: the plant's step, which the actuator model (if any) is stepped at."""
        self.locked = params["initial.locked"]
        self.temperature_k = params["thermal.initial_temperature"]
        self.heat_j = 0.0
        self.conserving_port = params["geometry.shift_linkage_control"] == "conserving_port"
        self.linkage = ShiftLinkage(params)
        self.faults = FaultMonitor(params, start_time_s)
        # The actuator model between the command and the normal force; None: the command is
        # the normal force itself (the ideal actuator).
        model = ACTUATOR_MODELS.get(params["actuator.model"])
        self.actuator = None if model is None else model(params, dt_s)
        self._configure_clutch(params)
        self._command_force_n = 0.0

    @property
    def actuator_kind(self) -> str:
        """The command the clutch's actuator takes: the normal force (physical_signal), the
        force on the shift linkage body (conserving_port), or an actuator model's pressure or
        travel."""
        if self.actuator is not None:
            return actuator_command(self._params)
        return "shift_force" if self.conserving_port else "normal_force"

    def _configure_clutch(self, params: Params) -> None:
        """Derived constants of the parameters that take effect live."""
        self._params = params
        self._radius_m = effective_radius_m(params["geometry.outer_diameter"],
                                            params["geometry.inner_diameter"],
                                            params["geometry.half_angle"])
        self._coefficients = coefficient_function(params)
        self._tolerance_rad_s = params["friction.velocity_tolerance"]
        self._threshold_n = params["friction.threshold_force"]
        self._drag_nm_s = params["friction.viscous_drag_coefficient"]
        self._heat_capacity_j_k = params["thermal.mass"]
        self._ambient_k = params["thermal.ambient_temperature"]
        self._conductance_w_k = params["thermal.ambient_conductance"]
        self._max_temperature_k = params["limits.max_temperature"]
        # The fixed friction model under a physical-signal command: between parameter
        # changes the limits change only with the command and a power fault, so _contact
        # works them out once for each (they depend on neither temperature nor slip).
        self._constant_contact = (params["friction.model"] == "fixed"
                                  and not self.conserving_port)
        self._cached_contact = None  # (faults.blocks_power, _contact's answer)
        self._actuator_force_n = 0.0

    def apply_clutch_parameters(self, params: Params, normal_force_command_n: float) -> None:
        """Use new live values from the next step, keeping the state."""
        self._configure_clutch(params)
        if self.actuator is not None:
            self.actuator.configure(params, self.heat_j)
        self.set_normal_force_command(normal_force_command_n)  # the threshold may have changed
        travel_m, speed_m_s = self.linkage.travel_m, self.linkage.speed_m_s
        self.linkage = ShiftLinkage(params)
        self.linkage.travel_m, self.linkage.speed_m_s = travel_m, speed_m_s

    def set_normal_force_command(self, force_n: float) -> None:
        """The physical-signal command, worked out once per input change (with an actuator
        model, its force stands in for it)."""
        if self.actuator is not None:
            force_n = self.actuator.force_n
        self._command_force_n = self._after_threshold_n(max(0.0, force_n))
        self._cached_contact = None

    def set_actuator_command(self, value: float) -> None:
        """The actuator model's command (Pa or m), from the current step on."""
        self.actuator.give(value)

    def step_actuator(self) -> None:
        """The actuator one step on, after the step's heat (it sets the wear); a new force
        reaches the contact from the next step."""
        force_n = self.actuator.step(self.heat_j)
        if force_n != self._actuator_force_n:
            self._actuator_force_n = force_n
            self._command_force_n = self._after_threshold_n(force_n)
            self._cached_contact = None

    def _after_threshold_n(self, force_n: float) -> float:
        return force_n if force_n > self._threshold_n else 0.0

    def _applied_normal_force_n(self) -> float:
        """Normal force on the contact after the threshold, N (a pull reads as zero)."""
        if self.conserving_port:
            return self._after_threshold_n(self.linkage.contact_force_n())
        return self._command_force_n

    def _contact(self, slip_speed_rad_s: float) -> tuple[float, float, float]:
        """(normal force, kinetic and static torque limits) now, at this |slip|."""
        cached = self._cached_contact
        if cached is not None and cached[0] == self.faults.blocks_power:
            return cached[1]
        normal_force_n = self._applied_normal_force_n()
        contact = (normal_force_n, *self._torque_limits_nm(normal_force_n, slip_speed_rad_s))
        if self._constant_contact:
            self._cached_contact = (self.faults.blocks_power, contact)
        return contact

    def _torque_limits_nm(self, normal_force_n: float, slip_speed_rad_s: float
                          ) -> tuple[float, float]:
        """(kinetic, static) friction torque magnitudes at this force and |slip|."""
        if self.faults.blocks_power:
            return 0.0, 0.0
        kinetic, static = self._coefficients(self.temperature_k, slip_speed_rad_s)
        return kinetic * normal_force_n * self._radius_m, static * normal_force_n * self._radius_m

    def _add_heat(self, energy_j: float) -> None:
        self.heat_j += energy_j
        self.temperature_k += energy_j / self._heat_capacity_j_k

    def _step_thermal(self, work_j: float, dt_s: float) -> bool:
        """C dT/dt = P + G (T_amb - T), the conductance implicit; whether the new
        temperature is within the limit (_temperature_within_limit, without another call)."""
        self.heat_j += work_j
        capacity, conductance = self._heat_capacity_j_k, self._conductance_w_k
        temperature_k = self.temperature_k = (
            (capacity * self.temperature_k + work_j + dt_s * conductance * self._ambient_k)
            / (capacity + dt_s * conductance))
        return 0.0 <= temperature_k <= self._max_temperature_k

    def _temperature_within_limit(self) -> bool:
        """False beyond limits.max_temperature, and for NaN."""
        return 0.0 <= self.temperature_k <= self._max_temperature_k

    def reset_fault(self) -> None:
        self.faults.reset_fault()
