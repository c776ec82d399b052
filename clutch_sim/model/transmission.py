"""The general driveline: planetary gear sets, brakes, one-way clutches, torsional springs and
quadratic drag beside the shafts, clutches and gears of `driveline.py`.

The lock and unlock decisions are DrivelinePlant's, clutch for clutch; what differs is the
kinematics and the integration:

- Speeds live on the general constraint basis (`constraint_basis.py`): w = N q, with the
  housing `ground` a pinned shaft of its own, so a brake is a clutch with ground at one end.
- A one-way clutch is one element with one constraint torque: it locks at zero slip engaged or
  not, and its freewheel holds any torque that keeps its slip from going negative
  (`clutch_mode.can_hold`).
- Springs are elastic, not constraints. Each step is implicit midpoint in the springs (the
  twist advances by the step's mean twist rate, the spring torque is held at the mid-step
  twist and rate), backward Euler in the linear damping and the clutches' drag, and
  linearised backward Euler in the quadratic drag (-q |w_n| w_(n+1)): one linear system over
  the free coordinates, (M + h D + h^2/4 G^T K G + h/2 G^T C G) dq = h (...), so an
  undamped spring network keeps its energy exactly and no step adds any.
- Every loss is the work of its torque over the mean speed of the motion it acts in; where a
  step is split at a zero slip, the part up to it is solved again over its own length, so the
  work of the applied torques equals the change of kinetic and spring energy plus the heat and
  the dissipated energies, to rounding.
"""

import numpy as np

from clutch_sim.config.speed_constraints import GROUND, clutch_row, gear_row, planetary_row
from clutch_sim.model.constraint_basis import BasisTopology, SparseRows
from clutch_sim.model.driveline import DrivelinePlant, DrivelineSample, SpringSample
from clutch_sim.model.stop import StateLimitError


class TransmissionPlant(DrivelinePlant):
    """A driveline on the general constraint basis; shafts, clutches and springs sorted by
    name inside, listed outside."""

    HOUSINGS = 1
    __slots__ = ("_fixed_rows", "_clutch_rows", "_listed_springs", "_spring_ends",
                 "_spring_rows", "_twists_rad", "_spring_dissipated_j", "_quadratic_drags",
                 "_dragged_shafts", "_stiffnesses", "_spring_dampings", "_step_maps")

    def _prepare_constraints(self, driveline, index: dict[str, int]) -> None:
        shaft_count = len(driveline.shafts) + self.HOUSINGS

        def dense(row: dict[str, float]) -> np.ndarray:
            vector = np.zeros(shaft_count)
            for name, coefficient in row.items():
                vector[index[name]] += coefficient
            return vector

        pinned = np.zeros(shaft_count)
        pinned[index[GROUND]] = 1.0
        self._fixed_rows = np.array(
            [dense(gear_row(g)) for g in sorted(driveline.gears, key=lambda g: g.name)]
            + [dense(planetary_row(p)) for p in sorted(driveline.planetaries,
                                                       key=lambda p: p.name)]
            + [pinned])
        clutches = sorted(driveline.clutches, key=lambda c: c.name)
        self._clutch_rows = np.array([dense(clutch_row(c)) for c in clutches]).reshape(
            len(clutches), shaft_count)
        springs = sorted(driveline.springs, key=lambda s: s.name)
        self.spring_names = [spring.name for spring in driveline.springs]
        self._listed_springs = [[s.name for s in springs].index(name)
                                for name in self.spring_names]
        self._spring_ends = [(index[s.base], index[s.follower]) for s in springs]
        self._spring_rows = np.array([dense(clutch_row(s)) for s in springs]).reshape(
            len(springs), shaft_count)  # a twist rate is a slip: follower minus base
        self._twists_rad = [spring.initial_twist_rad for spring in springs]
        self._spring_dissipated_j = [0.0] * len(springs)

    def _configure(self, params) -> None:
        super()._configure(params)
        driveline = params.driveline
        shafts = sorted(driveline.shafts, key=lambda s: s.name)
        self._quadratic_drags = [s.quadratic_drag_nm_s2_rad2 for s in shafts] + [0.0]
        self._dragged_shafts = [(i, q) for i, q in enumerate(self._quadratic_drags) if q]
        springs = sorted(driveline.springs, key=lambda s: s.name)
        self._stiffnesses = [spring.stiffness_nm_rad for spring in springs]
        self._spring_dampings = [spring.damping_nm_s_rad for spring in springs]
        # Per locked set, the whole step's map from the torques on the shafts to the change
        # of q, h (the step matrix)^-1 N^T with the linear damping, and the terms of one
        # quadratic drag's update to it (_whole_step_map).
        self._step_maps: dict[frozenset[int], tuple] = {}

    def _topology_for(self, locked: frozenset[int]) -> BasisTopology:
        topology = self._topologies.get(locked)
        if topology is None:
            topology = BasisTopology(locked, self._fixed_rows, self._clutch_rows,
                                     self._spring_rows, self._inertias)
            self._topologies[locked] = topology
        return topology

    # -- torques ----------------------------------------------------------------------

    def _shaft_torques(self, shaft_speeds, decision, unlocked) -> list[float]:
        """DrivelinePlant's (inputs, damping, the unlocked clutches), the quadratic drag and
        the springs at the current twists."""
        torques = super()._shaft_torques(shaft_speeds, decision, unlocked)
        for i, drag in self._dragged_shafts:
            torques[i] -= drag * shaft_speeds[i] * abs(shaft_speeds[i])
        for s, torque_nm in enumerate(self._spring_torques(shaft_speeds)):
            base, follower = self._spring_ends[s]
            torques[follower] += torque_nm
            torques[base] -= torque_nm
        return torques

    def _spring_torques(self, shaft_speeds: list[float]) -> list[float]:
        """Each spring's torque on its follower now: -(k theta + c dtheta/dt)."""
        return [-(k * twist + c * (shaft_speeds[follower] - shaft_speeds[base]))
                for k, c, twist, (base, follower) in zip(
                    self._stiffnesses, self._spring_dampings, self._twists_rad,
                    self._spring_ends, strict=True)]

    def _constraint_torques(self, topology, group_speeds, slips, decision) -> dict[int, float]:
        current = topology is self._topology and group_speeds is self._speeds
        shaft_speeds = (self._shaft_speeds() if current
                        else topology.shaft_speeds(group_speeds))
        return topology.constraint_torques(
            self._shaft_torques(shaft_speeds, decision, topology.unlocked_in_order))

    def _group_accelerations(self, topology, torques: list[float]) -> list[float]:
        return topology.accelerations(torques)

    def _coupling_torques(self, topology, shaft_speeds, decision) -> list[float]:
        """J_i a_i less the shaft's own torques (input, damping, quadratic drag)."""
        accelerations = topology.shaft_speeds(topology.accelerations(
            self._shaft_torques(shaft_speeds, decision, topology.unlocked_in_order)))
        return [j * a - (t - b * w - q * w * abs(w)) for j, a, t, b, q, w in zip(
            self._inertias, accelerations, self._torques_nm, self._dampings,
            self._quadratic_drags, shaft_speeds, strict=True)]

    # -- one motion -------------------------------------------------------------------

    def _step_dampings(self) -> list[float]:
        """Linear damping plus the quadratic drag linearised at the current speeds: the
        coefficients of a motion from them."""
        if not self._dragged_shafts:
            return self._dampings
        return [b + q * abs(w) for b, q, w in zip(self._dampings, self._quadratic_drags,
                                                  self._shaft_speeds(), strict=True)]

    def _speed_change(self, topology, decision, slips, h, whole_step) -> list[float]:
        """The change of the free coordinates over h: the one linear system of the module
        docstring, from the current speeds, slips and twists."""
        speeds, dampings = self._shaft_speeds(), self._step_dampings()
        forces = [t - b * w for t, b, w in zip(self._torques_nm, dampings, speeds,
                                               strict=True)]
        unlocked_nm = self._unlocked_torques(topology.unlocked_in_order, slips, decision)
        for k in topology.unlocked_in_order:
            base, follower = self._ends[k]
            forces[follower] += unlocked_nm[k]
            forces[base] -= unlocked_nm[k]
        for k, c, twist, (base, follower) in zip(self._stiffnesses, self._spring_dampings,
                                                 self._twists_rad, self._spring_ends,
                                                 strict=True):
            rate = speeds[follower] - speeds[base]
            torque_nm = -(k * (twist + 0.5 * h * rate) + c * rate)
            forces[follower] += torque_nm
            forces[base] -= torque_nm
        if not whole_step or len(self._dragged_shafts) > 1:  # a matrix of its own
            return (h * np.linalg.solve(self._step_matrix(topology, h, dampings),
                                        topology.basis.T @ forces)).tolist()
        step = self._step_maps.get(topology.locked)
        if step is None:
            step = self._step_maps[topology.locked] = self._whole_step_map(topology, h)
        step_map, drag_terms = step
        change = step_map @ forces
        if drag_terms is None:
            return change
        # One shaft i with quadratic drag: the step matrix is the cached one, H0, plus
        # c n n^T (n its row of N, c = h q |w_i|); Sherman-Morrison gives the change from
        # u = H0^-1 n, s = n.u and r = h N u as H0^-1 g - c (r.f) / (1 + c s) u.
        (shaft, drag), (u, r, s) = self._dragged_shafts[0], drag_terms
        c = h * drag * abs(speeds[shaft])
        if not c:
            return change
        scale = c * sum(x * f for x, f in zip(r, forces, strict=True)) / (1.0 + c * s)
        return [dq - scale * x for dq, x in zip(change, u, strict=True)]

    def _whole_step_map(self, topology, h: float) -> tuple:
        """(h H0^-1 N^T as sparse rows, (u, r, s) of the one shaft with quadratic drag or
        None): H0 the step matrix of the linear damping alone."""
        step_matrix = self._step_matrix(topology, h, self._dampings)
        step_map = SparseRows(h * np.linalg.solve(step_matrix, topology.basis.T))
        if not self._dragged_shafts:
            return step_map, None
        ((shaft, _),) = self._dragged_shafts
        u = np.linalg.solve(step_matrix, topology.basis[shaft])
        return step_map, (u.tolist(), (h * topology.basis @ u).tolist(),
                          float(topology.basis[shaft] @ u))

    def _step_matrix(self, topology, h: float, dampings: list[float]) -> np.ndarray:
        """M + h (N^T D N + the slipping clutches' drag) + the springs' h^2/4 k + h/2 c."""
        basis = topology.basis
        matrix = topology.mass + h * (basis.T * dampings) @ basis
        for k in topology.unlocked_in_order:
            drag_nm_s = self.clutches[k]._drag_nm_s
            if drag_nm_s:
                row = topology.slip_matrix[k]
                matrix += h * drag_nm_s * np.outer(row, row)
        for k, c, row in zip(self._stiffnesses, self._spring_dampings,
                             topology.twist_matrix, strict=True):
            matrix += (0.25 * h * h * k + 0.5 * h * c) * np.outer(row, row)
        return matrix

    def _part_to_crossing(self, decision, motion, remaining, fraction, crossing_speeds,
                          holding) -> tuple:
        """The motion up to the crossing, solved again over its own length: springs and
        drag make a step's speeds no linear function of its length."""
        return self._motion(decision, remaining * fraction)

    def _advance(self, decision, motion, work_j, to_crossing=False) -> None:
        """DrivelinePlant's on the shaft speeds, every angle trapezoidal (so a spring's twist
        is its shafts' angles apart), with the motion's damping and drag coefficients; and
        the springs: the twist by the mean twist rate, the damping's work."""
        topology, h, _, _, new_speeds, slipping, old_slips, new_slips = motion
        start, dampings = self._shaft_speeds(), self._step_dampings()  # the motion's own
        end = topology.shaft_speeds(new_speeds)
        half_h = 0.5 * h
        self._angles = [angle + half_h * (w0 + w1)
                        for angle, w0, w1 in zip(self._angles, start, end, strict=True)]
        dissipated = self._shaft_dissipated_j
        for i, damping in enumerate(dampings):
            if damping:
                dissipated[i] += half_h * damping * end[i] * (start[i] + end[i])
        self._add_work(decision, slipping, old_slips, new_slips, h, work_j)
        self._speeds, self._w, self._slips = new_speeds, end, new_slips
        for s, (base, follower) in enumerate(self._spring_ends):
            rate = 0.5 * ((start[follower] - start[base]) + (end[follower] - end[base]))
            self._twists_rad[s] += h * rate
            self._spring_dissipated_j[s] += h * self._spring_dampings[s] * rate * rate

    def _step(self) -> None:
        super()._step()  # its check of the coordinates: whether they are finite
        max_speed = self._max_speed_rad_s
        for speed in self._shaft_speeds():
            if not abs(speed) <= max_speed:  # NaN: beyond
                raise StateLimitError(self._limit_breach())

    def sample(self) -> DrivelineSample:
        sample = super().sample()
        torques_nm = self._spring_torques(self._shaft_speeds())
        return sample._replace(springs=tuple(
            SpringSample(torques_nm[s], self._twists_rad[s], self._spring_dissipated_j[s])
            for s in self._listed_springs))
