"""The cone clutch between two shaft inertias, stepped at a fixed internal rate.

Sign conventions (model notes): slip w = wF - wB; the clutch torque tau_c acts on the follower
and -tau_c on the base:
    J_B dwB/dt = tau_drive - tau_c - b_B wB
    J_F dwF/dt = tau_c - tau_load - b_F wF
    slipping: tau_c = -sgn(w) kK FN r_eff - c_visc w
    locked:   the shafts move as one; tau_c is the constraint torque.

Integration: the friction torque is held over a step; the linear terms (viscous drag, shaft
damping, thermal conductance, linkage contacts) are implicit, so no parameter set makes the
state diverge. The slip work of a step is tau_K times the step's mean slip, which is exactly
the kinetic energy the step removes; locking merges the speeds conserving momentum and adds
the (tiny) relative kinetic energy left to the heat.
"""

import math
from typing import NamedTuple

from clutch_sim.config.parameters import Params
from clutch_sim.model.clutch_mode import can_hold, next_mode
from clutch_sim.model.cone_clutch import ClutchSample, ConeClutch
from clutch_sim.model.stop import StateLimitError
from clutch_sim.sim_time import time_at_step_s


class Inputs(NamedTuple):
    """Commands held over a publish period. normal_force_n is used in physical_signal mode,
    shift_force_n in conserving_port mode, actuator_command by an actuator model (its
    pressure_command in Pa or position_command in m) instead of either."""

    normal_force_n: float = 0.0
    shift_force_n: float = 0.0
    drive_torque_nm: float = 0.0
    load_torque_nm: float = 0.0
    actuator_command: float = 0.0


# The plant's outputs at one instant (SI units, temperature in K): time, the two shafts,
# then the clutch's own outputs (the fields of ClutchSample, as a driveline reports each).
Sample = NamedTuple("Sample", [
    ("time_s", float),
    ("base_angle_rad", float),
    ("follower_angle_rad", float),
    ("base_speed_rad_s", float),
    ("follower_speed_rad_s", float),
    *ClutchSample.__annotations__.items(),
])


class _Decision(NamedTuple):
    """What the coming step uses, derived from the state and the inputs."""

    locked: bool
    slip_direction: float
    normal_force_n: float
    engaged: bool
    kinetic_torque_nm: float
    static_limit_nm: float
    common_speed_rad_s: float
    constraint_torque_nm: float


class ClutchPlant(ConeClutch):
    """State and stepping of the clutch-plus-inertias plant: the cone clutch and the two
    shafts it joins. Not thread safe."""

    def __init__(self, params: Params, start_steps: int = 0, track_losses: bool = False):
        """The initial state of `params`; the clock starts at `start_steps` internal steps
        (a reset keeps simulated time running forward). `track_losses`: add up the damping
        and drag work (`*_dissipated_j`), which a driveline reports and the single clutch
        does not."""
        self.params = params
        self.step_rate_hz = params["sim.step_rate"]
        self.dt_s = 1.0 / self.step_rate_hz
        self.steps = start_steps
        super().__init__(params, self.dt_s, self.time_s)
        self.base_angle_rad = 0.0
        # Energy the linear losses took since the start: each shaft's damping, the drag.
        self._track_losses = track_losses
        self.base_dissipated_j = self.follower_dissipated_j = self.drag_dissipated_j = 0.0
        self.follower_angle_rad = 0.0
        self.base_speed_rad_s = params["initial.base_speed"]
        self.follower_speed_rad_s = params["initial.follower_speed"]
        self._configure(params)
        self.inputs: Inputs | None = None
        self.set_inputs(Inputs(drive_torque_nm=params["plant.drive_torque"],
                               load_torque_nm=params["plant.load_torque"]))
        self.faults.update(self.time_s, self.temperature_k)

    def _configure(self, params: Params) -> None:
        """Derived constants of the shafts' parameters that take effect live."""
        self._jb = params["plant.base_inertia"]
        self._jf = params["plant.follower_inertia"]
        self._bb = params["plant.base_damping"]
        self._bf = params["plant.follower_damping"]
        self._max_speed_rad_s = params["limits.max_speed"]

    def apply_live_parameters(self, params: Params) -> None:
        """Use a new validated parameter set from the next step, keeping the state. Only the
        parameters marked `live` in the schema change anything; the rest wait for a reset."""
        self.params = params
        self._configure(params)
        self.apply_clutch_parameters(params, self.inputs.normal_force_n)

    @property
    def time_s(self) -> float:
        return time_at_step_s(self.steps, self.step_rate_hz)

    def set_inputs(self, inputs: Inputs) -> None:
        """Commands for the coming steps; every value must be finite."""
        if inputs is self.inputs:
            return  # held over another period
        for name, value in zip(Inputs._fields, inputs, strict=True):
            if not math.isfinite(value):
                raise ValueError(f"input {name} must be finite, got {value}")
        self.inputs = inputs
        if self.actuator is not None:
            self.set_actuator_command(inputs.actuator_command)
        self.set_normal_force_command(inputs.normal_force_n)

    def fault_refusal(self) -> str:
        """Why an external fault trigger would be refused now ('' if it would fire)."""
        return self.faults.refusal()

    def trigger_fault(self) -> str:
        """External fault trigger: '' on success, else the reason it was refused."""
        return self.faults.trigger(self.time_s)

    def advance(self, steps: int) -> None:
        """Integrate `steps` internal steps with the current inputs."""
        for _ in range(steps):
            self._step()

    def _constraint_torque_nm(self, common_speed_rad_s: float) -> float:
        """Torque on the follower that keeps both shafts at one common speed."""
        drive_nm, load_nm = self.inputs.drive_torque_nm, self.inputs.load_torque_nm
        return (self._jf * (drive_nm - self._bb * common_speed_rad_s)
                + self._jb * (load_nm + self._bf * common_speed_rad_s)) / (self._jb + self._jf)

    def _decide(self) -> _Decision:
        wb, wf = self.base_speed_rad_s, self.follower_speed_rad_s
        slip = wf - wb
        normal_force_n = self._applied_normal_force_n()
        kinetic_nm, static_nm = self._torque_limits_nm(normal_force_n, abs(slip))
        engaged = kinetic_nm > 0.0
        common = wb if self.locked else (self._jb * wb + self._jf * wf) / (self._jb + self._jf)
        constraint_nm = self._constraint_torque_nm(common)
        mode = next_mode(self.locked, slip, self._tolerance_rad_s, engaged, constraint_nm,
                         static_nm, self.faults.blocks_unlock)
        return _Decision(mode.locked, mode.slip_direction, normal_force_n, engaged, kinetic_nm,
                         static_nm, common, constraint_nm)

    def _step(self) -> None:
        decision = self._decide()
        dt = self.dt_s
        if decision.locked:
            if not self.locked:
                self._merge(self.base_speed_rad_s, self.follower_speed_rad_s)
            work_j = 0.0
            self._step_locked(decision.common_speed_rad_s, dt)
        else:
            self.locked = False
            work_j = self._step_slipping(decision)
        self._step_thermal(work_j, dt)
        if self.conserving_port:
            self.linkage.step(self.inputs.shift_force_n, dt)
        elif self.actuator is not None:
            self.step_actuator()
        self.steps += 1
        # One comparison chain per step, false for NaN too: nothing beyond the limits (or
        # not finite) is ever sampled.
        if not (abs(self.base_speed_rad_s) <= self._max_speed_rad_s
                and abs(self.follower_speed_rad_s) <= self._max_speed_rad_s
                and 0.0 <= self.temperature_k <= self._max_temperature_k):
            raise StateLimitError(self._limit_breach())
        if self.faults.automatic:
            self.faults.update(self.time_s, self.temperature_k)

    def _limit_breach(self) -> str:
        max_speed, max_temperature = self._max_speed_rad_s, self._max_temperature_k
        for what, speed in (("base", self.base_speed_rad_s),
                            ("follower", self.follower_speed_rad_s)):
            if not abs(speed) <= max_speed:
                return (f"{what} shaft speed {speed} rad/s is beyond limits.max_speed "
                        f"({max_speed:g} rad/s)")
        return (f"clutch temperature {self.temperature_k} K is beyond limits.max_temperature "
                f"({max_temperature:g} K)")

    def _merge(self, base_speed_rad_s: float, follower_speed_rad_s: float) -> None:
        """Lock: both shafts take the momentum-conserving common speed; the relative kinetic
        energy J_B J_F / (J_B + J_F) w^2 / 2 left (|w| within the tolerance) is dissipated
        in the contact."""
        jb, jf = self._jb, self._jf
        slip = follower_speed_rad_s - base_speed_rad_s
        self._add_heat(0.5 * jb * jf / (jb + jf) * slip * slip)
        common = (jb * base_speed_rad_s + jf * follower_speed_rad_s) / (jb + jf)
        self.base_speed_rad_s = self.follower_speed_rad_s = common
        self.locked = True

    def _step_locked(self, speed_rad_s: float, dt: float) -> None:
        inertia = self._jb + self._jf
        net_torque_nm = self.inputs.drive_torque_nm - self.inputs.load_torque_nm
        damping = self._bb + self._bf
        speed = (speed_rad_s
                 + dt * (net_torque_nm - damping * speed_rad_s) / (inertia + dt * damping))
        if self._track_losses:
            self._dissipate(speed_rad_s, speed, speed_rad_s, speed, 0.0, 0.0, dt)
        self.base_speed_rad_s = self.follower_speed_rad_s = speed
        self.base_angle_rad += dt * speed
        self.follower_angle_rad += dt * speed

    def _step_slipping(self, decision: _Decision) -> float:
        """One slipping step; returns the friction work dissipated, J. When the slip crosses
        zero within the step and the clutch can hold, it locks at the crossing instant and
        spends the rest of the step locked."""
        dt, jb, jf, drag = self.dt_s, self._jb, self._jf, self._drag_nm_s
        wb, wf = self.base_speed_rad_s, self.follower_speed_rad_s
        slip = wf - wb
        friction_on_base_nm = decision.slip_direction * decision.kinetic_torque_nm
        # Backward Euler in the speeds for the viscous terms: a 2x2 linear system in the
        # speed increments (so a shaft with no torque on it keeps its speed exactly).
        a11 = jb + dt * (drag + self._bb)
        a22 = jf + dt * (drag + self._bf)
        a12 = -dt * drag
        r1 = dt * (self.inputs.drive_torque_nm + friction_on_base_nm - self._bb * wb
                   + drag * slip)
        r2 = -dt * (self.inputs.load_torque_nm + friction_on_base_nm + self._bf * wf
                    + drag * slip)
        det = a11 * a22 - a12 * a12
        wb_new = wb + (r1 * a22 - a12 * r2) / det
        wf_new = wf + (a11 * r2 - a12 * r1) / det
        slip_new = wf_new - wb_new
        direction = decision.slip_direction
        if direction != 0.0 and direction * slip_new <= 0.0 and slip_new != slip:
            # The slip reaches zero within the step, at this fraction of it.
            fraction = slip / (slip - slip_new)
            wb_zero = wb + fraction * (wb_new - wb)
            wf_zero = wf + fraction * (wf_new - wf)
            common = (jb * wb_zero + jf * wf_zero) / (jb + jf)
            # kS depends on temperature only, which holds over the step: the decision's
            # static limit is the limit at zero slip.
            if can_hold(decision.engaged, self._constraint_torque_nm(common),
                        decision.static_limit_nm, self.faults.blocks_unlock):
                self.base_angle_rad += fraction * dt * 0.5 * (wb + wb_zero)
                self.follower_angle_rad += fraction * dt * 0.5 * (wf + wf_zero)
                if self._track_losses:
                    self._dissipate(wb, wb_zero, wf, wf_zero, slip, 0.0, fraction * dt)
                self._merge(wb_zero, wf_zero)
                self._step_locked(common, (1.0 - fraction) * dt)
                return friction_on_base_nm * 0.5 * slip * fraction * dt
        if self._track_losses:
            self._dissipate(wb, wb_new, wf, wf_new, slip, slip_new, dt)
        self.base_speed_rad_s, self.follower_speed_rad_s = wb_new, wf_new
        self.base_angle_rad += dt * wb_new
        self.follower_angle_rad += dt * wf_new
        return max(0.0, friction_on_base_nm * 0.5 * (slip + slip_new) * dt)

    def _dissipate(self, wb0: float, wb1: float, wf0: float, wf1: float, slip0: float,
                   slip1: float, dt: float) -> None:
        """The damping and drag work of a step from (0) to (1): each torque, implicit, at
        the end speed, over the mean speed."""
        if self._bb:
            self.base_dissipated_j += self._bb * wb1 * 0.5 * (wb0 + wb1) * dt
        if self._bf:
            self.follower_dissipated_j += self._bf * wf1 * 0.5 * (wf0 + wf1) * dt
        if self._drag_nm_s and slip1:
            self.drag_dissipated_j += self._drag_nm_s * slip1 * 0.5 * (slip0 + slip1) * dt

    def actuator_command(self, clutch: str = "") -> str:
        """The input the actuator of the clutch commands (`clutch`: none but the one)."""
        return self.actuator_kind

    def actuator_speeds_m_s(self) -> tuple[float, ...]:
        """The rate of the actuator's position: an actuator model's, or the shift linkage's
        (0 unless it is a body: conserving_port)."""
        if self.actuator is not None:
            return (self.actuator.speed_m_s,)
        return (self.linkage.velocity_m_s,)

    def actuator_samples(self) -> tuple:
        """The actuator model's outputs (None for the ideal actuator)."""
        return (None if self.actuator is None else self.actuator.sample(),)

    def sample(self) -> Sample:
        """The outputs at the current instant, for the current inputs."""
        decision = self._decide()
        slip = self.follower_speed_rad_s - self.base_speed_rad_s
        if self.locked:
            torque_nm = decision.constraint_torque_nm
        else:
            torque_nm = (-decision.slip_direction * decision.kinetic_torque_nm
                         - self._drag_nm_s * slip)
        return Sample(
            time_s=self.time_s,
            base_angle_rad=self.base_angle_rad,
            follower_angle_rad=self.follower_angle_rad,
            base_speed_rad_s=self.base_speed_rad_s,
            follower_speed_rad_s=self.follower_speed_rad_s,
            slip_rad_s=slip,
            clutch_torque_nm=torque_nm,
            normal_force_n=decision.normal_force_n,
            temperature_k=self.temperature_k,
            power_w=abs(slip * decision.kinetic_torque_nm),
            heat_j=self.heat_j,
            locked=self.locked,
            engaged=decision.engaged,
            faulted=self.faults.active,
            shift_position_m=self.linkage.position_m,
        )
