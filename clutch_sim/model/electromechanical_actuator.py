"""A dry clutch's electromechanical actuator: a travel servo and the cushion spring's curve.

    each step:  x += clamp((x_cmd(t - dead_time) - x)(1 - exp(-dt / tau_a)),
                           -max_speed dt, max_speed dt)
    force:      F_n = force(x - wear), linear between the curve's points, zero below the
                first travel (the kiss point of a new clutch; wear moves it out by as much)
"""

import math

from clutch_sim.config.parameters import Params
from clutch_sim.model.actuator import Actuator, ActuatorSample, wear_m
from clutch_sim.model.tables import Table1D


class ElectromechanicalActuator(Actuator):
    """State: the servo's travel. Commands and outputs in SI units. Not thread safe."""

    def configure(self, params: Params, heat_j: float) -> None:
        """Live values from the next step, keeping the travel."""
        super().configure(params, heat_j)
        self._lag = -math.expm1(-self.dt_s
                                / params["actuator.electromechanical.servo_time_constant"])
        self._max_move_m = params["actuator.electromechanical.max_speed"] * self.dt_s
        travels = params["actuator.electromechanical.travel_vector"]
        self._first_travel_m = travels[0]
        self._force_curve = Table1D("actuator.electromechanical.force_vector", "travel",
                                    travels, params["actuator.electromechanical.force_vector"],
                                    "linear", "nearest")
        self._set_wear(wear_m(params, heat_j))

    def _set_wear(self, wear: float) -> None:
        self.wear_m = wear
        self.kiss_point_m = self._first_travel_m + wear
        self._update_force()

    def _update_force(self) -> None:
        travel_m = self.position_m - self.wear_m
        self.force_n = (self._force_curve(travel_m) if travel_m > self._first_travel_m
                        else 0.0)

    def sample(self) -> ActuatorSample:
        return ActuatorSample(self.position_m, self.speed_m_s, 0.0, self.kiss_point_m, 0.0,
                              self.wear_m, self.phase)

    def step(self, heat_j: float) -> float:
        """Advance one plant step (the clutch's heat so far sets the wear); returns the
        normal force at its end, N."""
        x_cmd = self._delay.advance()
        if self._wear_per_joule:
            self._set_wear(wear_m(self._params, heat_j))
        x = self.position_m
        move = (x_cmd - x) * self._lag
        limit = self._max_move_m
        if move > limit:
            move = limit
        elif move < -limit:
            move = -limit
        position_m = x + move
        if position_m == x:  # settled (a move below the travel's resolution)
            self.speed_m_s = 0.0
        else:
            self.position_m = position_m
            self.speed_m_s = move / self.dt_s
        if position_m != x:
            self._update_force()
        return self.force_n
