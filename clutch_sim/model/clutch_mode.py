"""The lock / unlock decision of the friction clutch, as a pure function of named quantities.

Kept apart from the integration so each case can be tested on its own.
"""

from typing import NamedTuple


class Mode(NamedTuple):
    """`locked`: the shafts move as one. Otherwise `slip_direction` (+1, -1 or 0) is the sign
    of the slip w = wF - wB the kinetic torque opposes during the coming step."""

    locked: bool
    slip_direction: float


def sign(value: float) -> float:
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def can_hold(engaged: bool, constraint_torque_nm: float, static_limit_nm: float,
             stuck_fault: bool, one_way: bool = False) -> bool:
    """Whether the clutch can keep (or take) the locked state: engaged with the torque that
    keeps the shafts together within the static limit, or faulted so it cannot unlock. A
    one-way clutch's freewheel also holds any torque that keeps its slip from going negative
    (a non-negative torque on the follower)."""
    return (stuck_fault or (one_way and constraint_torque_nm >= 0.0)
            or (engaged and abs(constraint_torque_nm) <= static_limit_nm))


def next_mode(locked: bool, slip_rad_s: float, velocity_tolerance_rad_s: float,
              engaged: bool, constraint_torque_nm: float, static_limit_nm: float,
              stuck_fault: bool) -> Mode:
    """Decide the mode for the coming step.

    A locked clutch stays locked while it can hold; it unlocks with slip starting in the
    direction the unbalanced torque pushes (a follower that needs more positive torque than
    the clutch can give falls behind, so w < 0). An unlocked clutch locks when its slip is
    within the tolerance and it can hold.
    """
    holds = can_hold(engaged, constraint_torque_nm, static_limit_nm, stuck_fault)
    if locked:
        return Mode(True, 0.0) if holds else Mode(False, -sign(constraint_torque_nm))
    if abs(slip_rad_s) < velocity_tolerance_rad_s and holds:
        return Mode(True, 0.0)
    if slip_rad_s != 0.0:
        return Mode(False, sign(slip_rad_s))
    return Mode(False, -sign(constraint_torque_nm))
