"""Friction coefficients kK and kS for each friction model of the block reference."""

from collections.abc import Callable

from clutch_sim.config.parameters import Params
from clutch_sim.model.tables import Table1D, Table2D

# (temperature_k, slip_speed_rad_s) -> (kinetic_coefficient, static_coefficient)
CoefficientFunction = Callable[[float, float], tuple[float, float]]


def coefficient_function(params: Params) -> CoefficientFunction:
    """Build the coefficient lookup for `friction.model`. Slip speed is |w| (tables are
    symmetric in w). A linearly extrapolated kinetic value is floored at zero."""
    model = params["friction.model"]
    interpolation = params["friction.interpolation"]
    extrapolation = params["friction.extrapolation"]
    static = params["friction.static_coefficient"]

    def table_1d(values_name: str, breakpoints_name: str, input_name: str) -> Table1D:
        return Table1D(values_name, input_name, params[breakpoints_name], params[values_name],
                       interpolation, extrapolation)

    if model == "fixed":
        fixed = (params["friction.kinetic_coefficient"], static)
        return lambda temperature_k, slip_speed_rad_s: fixed
    if model == "velocity":
        kinetic_of_speed = table_1d("friction.kinetic_coefficient_vector",
                                    "friction.relative_velocity_vector", "relative velocity")
        return lambda temperature_k, slip_speed_rad_s: (
            max(0.0, kinetic_of_speed(slip_speed_rad_s)), static)
    static_of_temperature = table_1d("friction.static_coefficient_vector",
                                     "friction.temperature_vector", "temperature")
    if model == "temperature":
        kinetic_of_temperature = table_1d("friction.kinetic_coefficient_vector",
                                          "friction.temperature_vector", "temperature")
        return lambda temperature_k, slip_speed_rad_s: (
            max(0.0, kinetic_of_temperature(temperature_k)),
            static_of_temperature(temperature_k))
    temperatures = params["friction.temperature_vector"]
    speeds = params["friction.relative_velocity_vector"]
    flat = params["friction.kinetic_coefficient_matrix"]
    rows = [flat[i * len(speeds):(i + 1) * len(speeds)] for i in range(len(temperatures))]
    kinetic_table = Table2D("friction.kinetic_coefficient_matrix", "temperature",
                            "relative velocity", temperatures, speeds, rows, interpolation,
                            extrapolation)
    return lambda temperature_k, slip_speed_rad_s: (
        max(0.0, kinetic_table(temperature_k, slip_speed_rad_s)),
        static_of_temperature(temperature_k))
