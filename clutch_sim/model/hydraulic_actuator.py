"""A wet clutch's hydraulic actuator: a valve, a piston against its return spring, the pack.

    valve:    tau_v dp_v/dt = p_cmd(t - dead_time) - p_v
    stroke:   A dx/dt = G (p_v - p_c),  p_c = (F0 + k x) / A   (massless piston, stiff oil)
    contact:  tau_c dp_c/dt = p_v - p_c,  F_n = A (p_c - p_kiss),
              p_kiss = (F0 + k (x_kiss + wear)) / A
    rest:     x = 0 while p_v <= F0 / A, and p_c = p_v

In the stroke, p_c is the spring's pressure, so tau_s dp_c/dt = p_v - p_c with
tau_s = A^2 / (G k): in every phase the chamber pressure lags the valve's through a first-order
lag, and the phases are ranges of p_c (below F0 / A at rest, up to p_kiss filling, above it in
contact). Between phase changes the two lags in series under a command held over the step have
an exact solution, used here; a phase change within a step is found on that solution and the
step goes on from there in the new phase. So no time constant is too short for the step, and
the end of fill is not rounded to a step.
"""

import math

from clutch_sim.config.parameters import Params
from clutch_sim.model.actuator import Actuator, ActuatorSample, wear_m
from clutch_sim.model.tables import Table1D

_BISECTIONS = 52  # a phase change located to 2^-52 of the step
_MAX_PHASES = 6  # phase changes one step may take (rest, fill and contact need three)
_SETTLED = 1e-13  # relative distance to the command taken as reaching it


def _lags(t_s: float, valve_rate: float, chamber_rate: float) -> tuple[float, float, float]:
    """(a_v, a_c, c) of the two lags in series over t_s, for p_v(t) = u + (p_v0 - u) a_v and
    p_c(t) = u + (p_c0 - u) a_c + (p_v0 - u) c; rates are 1 / tau."""
    a_v = math.exp(-valve_rate * t_s)
    a_c = math.exp(-chamber_rate * t_s)
    difference = chamber_rate - valve_rate
    exponent = difference * t_s
    if abs(exponent) < 1.0:  # close rates: the difference of exponentials without cancellation
        spread = t_s if exponent == 0.0 else -math.expm1(-exponent) / difference
        return a_v, a_c, chamber_rate * a_v * spread
    return a_v, a_c, chamber_rate / difference * (a_v - a_c)


class HydraulicActuator(Actuator):
    """State: the valve pressure p_v and the chamber pressure p_c (the stroke follows from
    p_c). Commands in Pa, outputs in SI units. Not thread safe."""

    def __init__(self, params: Params, dt_s: float):
        self.valve_pressure_pa = 0.0
        self.pressure_pa = 0.0
        super().__init__(params, dt_s)

    def configure(self, params: Params, heat_j: float) -> None:
        """Live values from the next step, keeping the pressures."""
        super().configure(params, heat_j)
        self._area_m2 = params["actuator.hydraulic.piston_area"]
        self._preload_n = params["actuator.hydraulic.return_spring_preload"]
        self._rate_n_m = params["actuator.hydraulic.return_spring_rate"]
        self._stroke_to_kiss_m = params["actuator.hydraulic.stroke_to_kiss"]
        self.rest_pressure_pa = self._preload_n / self._area_m2
        conductance = Table1D("actuator.hydraulic.conductance_vector", "oil temperature",
                              params["actuator.hydraulic.oil_temperature_vector"],
                              params["actuator.hydraulic.conductance_vector"], "linear",
                              "nearest")(params["actuator.hydraulic.oil_temperature"])
        self.stroke_time_constant_s = self._area_m2 ** 2 / (conductance * self._rate_n_m)
        self._valve_rate = 1.0 / params["actuator.hydraulic.valve_time_constant"]
        self._stroke_rate = 1.0 / self.stroke_time_constant_s
        self._contact_rate = 1.0 / params["actuator.hydraulic.pressure_build_up_time_constant"]
        self._valve_step = math.exp(-self._valve_rate * self.dt_s)
        self._stroke_step = _lags(self.dt_s, self._valve_rate, self._stroke_rate)
        self._contact_step = _lags(self.dt_s, self._valve_rate, self._contact_rate)
        self._set_wear(wear_m(params, heat_j))

    def _set_wear(self, wear: float) -> None:
        self.wear_m = wear
        self.kiss_point_m = self._stroke_to_kiss_m + wear
        self.kiss_pressure_pa = (self._preload_n + self._rate_n_m * self.kiss_point_m
                                 ) / self._area_m2
        self._update_outputs()

    def _update_outputs(self) -> None:
        """Stroke and force of the current chamber pressure and kiss point."""
        p_c, p_kiss = self.pressure_pa, self.kiss_pressure_pa
        if p_c >= p_kiss:
            self.position_m = self.kiss_point_m
            self.force_n = self._area_m2 * (p_c - p_kiss)
        else:
            self.position_m = max(0.0, (self._area_m2 * p_c - self._preload_n) / self._rate_n_m)
            self.force_n = 0.0

    def sample(self) -> ActuatorSample:
        return ActuatorSample(self.position_m, self.speed_m_s, self.pressure_pa,
                              self.kiss_point_m, self.kiss_pressure_pa, self.wear_m,
                              self.phase)

    def step(self, heat_j: float) -> float:
        """Advance one plant step (the clutch's heat so far sets the wear); returns the
        normal force at its end, N."""
        u = self._delay.advance()
        if self._wear_per_joule:
            self._set_wear(wear_m(self._params, heat_j))
        p_v, p_c = self.valve_pressure_pa, self.pressure_pa
        if p_v == u and p_c == u:  # settled: nothing moves
            self.speed_m_s = 0.0
            return self.force_n
        position_m = self.position_m
        self._advance(u, p_v, p_c)
        self._update_outputs()
        self.speed_m_s = (self.position_m - position_m) / self.dt_s
        return self.force_n

    def _advance(self, u: float, p_v: float, p_c: float) -> None:
        """p_v and p_c one step on under the delayed command u, phase by phase."""
        rest, p_kiss = self.rest_pressure_pa, self.kiss_pressure_pa
        h, whole = self.dt_s, True
        for _ in range(_MAX_PHASES):
            if p_c < rest or (p_c == rest and (p_v < rest or (p_v == rest and u <= rest))):
                # At rest: p_c follows p_v.
                a_v = self._valve_step if whole else math.exp(-self._valve_rate * h)
                p_v_end = u + (p_v - u) * a_v
                if p_v_end <= rest:
                    p_v = p_c = p_v_end
                    break
                # p_v reaches F0 / A within the step: the piston starts to move there.
                if p_v < rest:
                    h -= math.log((p_v - u) / (rest - u)) / self._valve_rate
                    p_v = rest
                p_c = rest
                whole = False
                continue
            # At the kiss pressure it is in contact when the chamber is about to rise (the
            # valve above it, or at it and rising: a kiss point at rest).
            in_contact = p_c > p_kiss or (p_c == p_kiss and (p_v > p_c
                                                             or (p_v == p_c and u > p_c)))
            rate = self._contact_rate if in_contact else self._stroke_rate
            if whole:
                a_v, a_c, c = self._contact_step if in_contact else self._stroke_step
            else:
                a_v, a_c, c = _lags(h, self._valve_rate, rate)
            p_v_end = u + (p_v - u) * a_v
            p_c_end = u + (p_c - u) * a_c + (p_v - u) * c
            if in_contact:
                boundary = p_kiss if p_c_end < p_kiss else None  # leaves the pack
            elif p_c_end > p_kiss:
                boundary = p_kiss  # reaches the pack: the end of fill
            else:
                boundary = rest if p_c_end < rest else None  # back at rest
            if boundary is None:
                p_v, p_c = p_v_end, p_c_end
                break
            t = self._crossing_s(u, p_v, p_c, rate, h, boundary)
            a_v, a_c, c = _lags(t, self._valve_rate, rate)
            p_v, p_c = u + (p_v - u) * a_v, boundary
            if boundary == rest and not in_contact:
                p_c = min(p_v, rest)  # at rest the chamber has the valve's pressure
            h -= t
            whole = False
        else:
            # Phase changes of no length, one after the other (a stroke slower than the
            # rounding at the rest pressure): the valve goes on alone to the step's end.
            p_v = u + (p_v - u) * math.exp(-self._valve_rate * h)
            if p_c <= rest and p_v <= rest:
                p_c = p_v
        # The exponential approach rounds to a value some ulps short of u for ever: within
        # SETTLED of it, take u, so a settled actuator costs nothing (step's shortcut).
        if abs(p_v - u) <= _SETTLED * u:
            p_v = u
            if abs(p_c - u) <= _SETTLED * u:
                p_c = u
        self.valve_pressure_pa, self.pressure_pa = p_v, p_c

    def _crossing_s(self, u: float, p_v: float, p_c: float, rate: float, h: float,
                    boundary: float) -> float:
        """When within (0, h] p_c reaches `boundary` (it does by h), by bisection."""
        below = p_c < boundary
        low, high = 0.0, h
        for _ in range(_BISECTIONS):
            t = 0.5 * (low + high)
            _, a_c, c = _lags(t, self._valve_rate, rate)
            if (u + (p_c - u) * a_c + (p_v - u) * c < boundary) == below:
                low = t
            else:
                high = t
        return high
