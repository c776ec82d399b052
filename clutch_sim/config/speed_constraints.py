"""The linear speed constraints of a driveline's elements, as rows {shaft: coefficient}
whose dot product with the shaft speeds is zero. Ground, the housing, has speed zero: it is
left out of every row.

numpy is imported inside the functions that need it: a single-clutch node never loads it.
"""

import math

GROUND = "ground"
CONSISTENCY_TOLERANCE = 1e-9  # relative


def _without_ground(row: dict[str, float]) -> dict[str, float]:
    return {name: c for name, c in row.items() if name != GROUND}


def gear_row(gear) -> dict[str, float]:
    """w_base - ratio w_follower = 0."""
    return _without_ground({gear.base: 1.0, gear.follower: -gear.ratio})


def planetary_row(planetary) -> dict[str, float]:
    """w_sun + ratio w_ring - (1 + ratio) w_carrier = 0."""
    return _without_ground({planetary.sun: 1.0, planetary.ring: planetary.ratio,
                            planetary.carrier: -(1.0 + planetary.ratio)})


def clutch_row(clutch) -> dict[str, float]:
    """The slip w_follower - w_base (zero when locked)."""
    return _without_ground({clutch.follower: 1.0, clutch.base: -1.0})


def holds(row: dict[str, float], speeds_rad_s: dict[str, float]) -> bool:
    """Whether the speeds (by shaft) satisfy the row, within the relative tolerance of its
    largest |coefficient x speed|."""
    terms = [coefficient * speeds_rad_s[name] for name, coefficient in row.items()]
    return abs(math.fsum(terms)) <= CONSISTENCY_TOLERANCE * max(map(abs, terms), default=0.0)


def forced_to_rest(rows: list[dict[str, float]], shafts: list[str]) -> list[str]:
    """The shafts, in order, whose speed the rows leave no value but 0: those whose unit
    vector lies in the rows' span. Decided by rank, which rounding cannot shift the way it
    shifts a computed null space."""
    import numpy as np

    matrix = _matrix(rows, shafts)
    rank = _rank(matrix)
    unit = np.eye(len(shafts))
    return [shaft for i, shaft in enumerate(shafts)
            if _rank(np.vstack([matrix, unit[i]])) == rank]


def fixed_ratio(rows: list[dict[str, float]], shafts: list[str], a: str, b: str) -> float | None:
    """w_a / w_b where the rows fix it; None where they leave it free (or b at rest)."""
    import numpy as np

    matrix = _matrix(rows, shafts)
    null = _null_space(matrix)
    along_a, along_b = null[:, shafts.index(a)], null[:, shafts.index(b)]
    if not along_b.any():
        return None
    ratio = float(along_a @ along_b / (along_b @ along_b))
    difference = np.zeros(len(shafts))
    difference[shafts.index(a)] += 1.0
    difference[shafts.index(b)] -= ratio
    return ratio if _rank(np.vstack([matrix, difference])) == _rank(matrix) else None


def _matrix(rows: list[dict[str, float]], shafts: list[str]):
    """The rows as a matrix over the shafts, each scaled to unit length (so that the rank's
    relative tolerance weighs every element alike, whatever its ratio)."""
    import numpy as np

    matrix = np.zeros((len(rows), len(shafts)))
    for i, row in enumerate(rows):
        for name, coefficient in row.items():
            matrix[i, shafts.index(name)] = coefficient
        matrix[i] /= np.linalg.norm(matrix[i])
    return matrix


def _null_space(matrix):
    """An orthonormal basis of the speeds the rows allow, one basis vector per row."""
    import numpy as np

    if not len(matrix):
        return np.eye(matrix.shape[1])
    _, singular, vt = np.linalg.svd(matrix)
    return vt[_rank_of(singular):]


def _rank(matrix) -> int:
    import numpy as np

    return _rank_of(np.linalg.svd(matrix, compute_uv=False) if len(matrix) else ())


def _rank_of(singular) -> int:
    """Singular values above the relative tolerance of the largest."""
    return sum(1 for s in singular if s > CONSISTENCY_TOLERANCE * singular[0])
