"""Shift linkage body of the conserving-port mode: a mass driven by the shift force that
presses on the clutch ring after a clearance. Its contact force is the clutch normal force."""

from clutch_sim.config.parameters import Params


class ShiftLinkage:
    """Translational body in its engaging coordinate `travel_m` (positive towards the ring,
    0 at the disengaged rest position); `position_m` is the signed physical position.

    Integrated with backward Euler on the linear spring-damper contacts, so it is stable for
    any stiffness, damping and step: the contact set is taken at the start of the step, and
    the ring is in contact only while it pushes.
    """

    def __init__(self, params: Params):
        self.mass_kg = params["shift_linkage.mass"]
        self.clearance_m = params["shift_linkage.clearance"]
        self.stiffness_n_m = params["shift_linkage.stop_stiffness"]
        self.damping_n_s_m = params["shift_linkage.stop_damping"]
        self.back_stop = params["shift_linkage.back_stop"]
        self.friction_n_s_m = params["shift_linkage.viscous_friction"]
        # A positive physical travel engages when the negative direction disengages.
        negative = params["shift_linkage.disengage_direction"] == "negative"
        self.engage_sign = 1.0 if negative else -1.0
        self.travel_m = 0.0
        self.speed_m_s = 0.0

    @property
    def position_m(self) -> float:
        return self.engage_sign * self.travel_m

    @property
    def velocity_m_s(self) -> float:
        """The rate of `position_m` (signed like it)."""
        return self.engage_sign * self.speed_m_s

    def contact_force_n(self) -> float:
        """Force of the ring stop on the linkage, N: the clutch normal force (never a pull)."""
        penetration_m = self.travel_m - self.clearance_m
        if penetration_m < 0.0:
            return 0.0
        return max(0.0, self.stiffness_n_m * penetration_m + self.damping_n_s_m * self.speed_m_s)

    def step(self, shift_force_n: float, dt_s: float) -> None:
        """Advance one step under a physical shift force, N."""
        k, b = self.stiffness_n_m, self.damping_n_s_m
        force_n = self.engage_sign * shift_force_n
        resistance = self.mass_kg + dt_s * self.friction_n_s_m
        if self.contact_force_n() > 0.0:  # pressing on the ring (a ring never pulls)
            resistance += dt_s * b + dt_s * dt_s * k
            force_n -= k * (self.travel_m - self.clearance_m)
        elif self.back_stop and self.travel_m < 0.0:
            resistance += dt_s * b + dt_s * dt_s * k
            force_n -= k * self.travel_m
        self.speed_m_s = (self.mass_kg * self.speed_m_s + dt_s * force_n) / resistance
        self.travel_m += dt_s * self.speed_m_s
