"""Cone contact geometry."""

import math


def effective_radius_m(outer_diameter_m: float, inner_diameter_m: float,
                       half_angle_deg: float) -> float:
    """Uniform-pressure effective torque radius of a cone clutch, m.

    r_eff = (do^3 - di^3) / (3 sin(alpha) (do^2 - di^2)); the 1/sin(alpha) is the wedge
    action of the cone. Needs do > di > 0 and 0 < alpha < 90 deg (checked by validation).
    """
    do, di = outer_diameter_m, inner_diameter_m
    return (do**3 - di**3) / (3.0 * math.sin(math.radians(half_angle_deg)) * (do**2 - di**2))
