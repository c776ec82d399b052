"""The general constraint basis of a driveline: shaft speeds as a linear map w = N q of free
coordinates q, for one set of locked clutches.

Gears, planetaries and locked clutches are linear speed constraints A w = 0 (the rows of
`clutch_sim.config.speed_constraints`). The housing, `ground`, is a shaft of its own here: the
last index, without inertia and pinned at zero by a row of its own, so a brake or a grounded
planetary member is an ordinary row. N spans the null space of A; Gauss-Jordan elimination
over the shafts in name order finds it, so the free coordinates are the speeds of the shafts no
pivot took, and nothing depends on the order a file lists elements in. Rows that over-determine
the speeds consistently (a clutch locking a planetary another locked clutch already locks) are
dropped by the elimination.

From N everything a step needs is assembled once per locked set, and kept as sparse rows
(`SparseRows`: these matrices are a few entries each, for which a Python loop beats a
numpy call several times over): the mass matrix
M = N^T J N, the momentum-conserving projection onto the constraints (a lock's impulse), each
clutch's and spring's rate as a row over q, and the constraint torque map: the locked
clutches' torques are what keeps the speeds in the null space under the torques on the
shafts; where locked clutches close a loop they are the minimum-norm split, as in
`rigid_groups.py`.
"""

import numpy as np

ELIMINATION_TOLERANCE = 1e-9  # relative to a row's largest coefficient, as the config checks
RIGID_TOLERANCE = 1e-9  # a clutch rate row this small (relative) is zero: the clutch is rigid


def free_speed_basis(rows: np.ndarray) -> np.ndarray:
    """N (shafts x free coordinates) with A N = 0 for the constraint rows A (rows x shafts):
    column j of N is the speeds when the j-th free shaft turns at 1 and the other free ones
    stand still."""
    shaft_count = rows.shape[1]
    if rows.shape[0] == 0:
        return np.eye(shaft_count)
    scale = np.abs(rows).max(axis=1, keepdims=True)
    reduced = rows / np.where(scale > 0.0, scale, 1.0)
    pivots: list[int] = []
    rank = 0
    for column in range(shaft_count):
        if rank == reduced.shape[0]:
            break
        candidate = rank + int(np.argmax(np.abs(reduced[rank:, column])))
        if abs(reduced[candidate, column]) <= ELIMINATION_TOLERANCE:
            continue
        reduced[[rank, candidate]] = reduced[[candidate, rank]]
        reduced[rank] /= reduced[rank, column]
        others = np.arange(reduced.shape[0]) != rank
        reduced[others] -= np.outer(reduced[others, column], reduced[rank])
        pivots.append(column)
        rank += 1
    free = [column for column in range(shaft_count) if column not in pivots]
    basis = np.zeros((shaft_count, len(free)))
    for j, column in enumerate(free):
        basis[column, j] = 1.0
        for row, pivot in enumerate(pivots):
            basis[pivot, j] = -reduced[row, column]
    return basis


class SparseRows:
    """A small matrix as its rows' nonzero (column, value) pairs, applied by plain loops."""

    def __init__(self, matrix: np.ndarray):
        self.rows = tuple(tuple((j, c) for j, c in enumerate(row) if c)
                          for row in matrix.tolist())

    def __matmul__(self, vector: list[float]) -> list[float]:
        result = []
        for row in self.rows:
            total = 0.0
            for j, c in row:
                total += c * vector[j]
            result.append(total)
        return result


def _rate_rows(rows: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """`rows` (each a slip or twist rate over the shafts) as rows over the free coordinates;
    a row whose shafts the basis turns at one speed is exactly zero, not a rounding error."""
    rates = rows @ basis
    size = np.abs(rows).max(axis=1, keepdims=True) * np.abs(basis).max(initial=0.0)
    rates[np.abs(rates).max(axis=1, initial=0.0) <= RIGID_TOLERANCE * size[:, 0]] = 0.0
    return rates


class BasisTopology:
    """The constraint basis for one set of locked clutches (indices in name order), with the
    interface DrivelinePlant uses of a rigid-groups Topology: "group speeds" are the free
    coordinates q. Lists in, lists out; numpy inside."""

    consistent = True  # a lock that brings shafts to rest is a lock like any other

    def __init__(self, locked: frozenset[int], fixed_rows: np.ndarray,
                 clutch_rows: np.ndarray, spring_rows: np.ndarray, inertias: list[float]):
        self.locked = locked
        self.locked_in_order = tuple(sorted(locked))
        self.unlocked_in_order = tuple(k for k in range(len(clutch_rows)) if k not in locked)
        locked_rows = clutch_rows[list(self.locked_in_order)]
        basis = free_speed_basis(np.vstack([fixed_rows, locked_rows]))
        self.basis = basis
        self.group_count = basis.shape[1]
        # No coordinate bounds a shaft's speed alone: the plant's check of the coordinates
        # catches only what is not finite, TransmissionPlant checks the shaft speeds.
        self.largest_factor = (0.0,) * self.group_count
        inertia = np.diag(inertias)
        mass = basis.T @ inertia @ basis
        mass_inverse = np.linalg.inv(mass) if self.group_count else mass
        self.mass = mass
        self.projection = mass_inverse @ basis.T @ inertia
        self.acceleration_map = mass_inverse @ basis.T  # q'' per shaft torque
        self.slip_matrix = _rate_rows(clutch_rows, basis)
        self.rigid = frozenset(k for k, row in enumerate(self.slip_matrix) if not row.any())
        self.twist_matrix = _rate_rows(spring_rows, basis)
        self.constraint_map = self._constraint_map(fixed_rows, locked_rows, inertia,
                                                   basis @ self.acceleration_map)
        self._speeds = SparseRows(basis)
        self._slips = SparseRows(self.slip_matrix)
        self._slip_rows = self._slips.rows
        self._accelerations = SparseRows(self.acceleration_map)
        self._constraints = SparseRows(self.constraint_map)

    @staticmethod
    def _constraint_map(fixed_rows: np.ndarray, locked_rows: np.ndarray,
                        inertia: np.ndarray, shaft_accelerations: np.ndarray) -> np.ndarray:
        """C (locked clutches x shafts): their torques on their followers, C tau, under the
        torques tau on the shafts. With the fixed constraints' basis N_F, whose coordinates
        their own reactions leave alone: N_F^T A_L^T lambda = N_F^T (J w'' - tau)."""
        if not len(locked_rows):
            return np.zeros((0, inertia.shape[0]))
        fixed_basis = free_speed_basis(fixed_rows)
        residual = inertia @ shaft_accelerations - np.eye(inertia.shape[0])
        return np.linalg.pinv(fixed_basis.T @ locked_rows.T) @ fixed_basis.T @ residual

    def shaft_speeds(self, group_speeds: list[float]) -> list[float]:
        return self._speeds @ group_speeds

    def group_speeds(self, shaft_speeds: list[float], inertias: list[float]) -> list[float]:
        """The coordinates after the impulse through the constraints that makes these shaft
        speeds satisfy them, conserving momentum: q = M^-1 N^T J w (exact for speeds that
        already do)."""
        return (self.projection @ shaft_speeds).tolist()

    def slips(self, group_speeds: list[float]) -> list[float]:
        """Every clutch's slip, indexed by clutch; zero for the rigid ones."""
        return self._slips @ group_speeds

    def slip(self, k: int, group_speeds: list[float]) -> float:
        return sum(c * group_speeds[j] for j, c in self._slip_rows[k])

    def accelerations(self, torques: list[float]) -> list[float]:
        """q'' under these torques on the shafts (explicit)."""
        return self._accelerations @ torques

    def constraint_torques(self, torques: list[float]) -> dict[int, float]:
        """Each locked clutch's torque on its follower under these torques on the shafts."""
        return dict(zip(self.locked_in_order, self._constraints @ torques, strict=True))
