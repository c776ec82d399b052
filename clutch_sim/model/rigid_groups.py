"""Rigid groups of a driveline: the shafts that gears and locked clutches make move as one.

Shafts joined by gears form gear bodies once, at start (a gear never slips). Locked clutches
join gear bodies into rigid groups; a group has one speed v, and shaft i in it turns at
factor_i * v. Everything here is assembled in the order of the shaft and clutch indices,
which the plant sorts by name, so no result depends on the order a file lists them in.

Constraint torques: a locked clutch's torque is what keeps its group rigid under the torques
on the group's shafts. Within a tree of locked clutches it is unique. Where locked clutches
close a loop (two in parallel, both clutches of a DCT on equal ratios) it is not; the group
then takes the least-squares split (the minimum-norm torques that hold it together: equal
shares for parallel clutches), and a loop through a gear body passes its torque through the
rigid gears, so a locked clutch in parallel with a gear path carries nothing.
"""

import math
from dataclasses import dataclass

from clutch_sim.config.driveline import close_ratios


@dataclass(frozen=True)
class GearBodies:
    """`body_of[i]`: the gear body of shaft i; `factor[i]`: its speed / the body's speed."""

    body_of: tuple[int, ...]
    factor: tuple[float, ...]
    count: int


def gear_bodies(shaft_count: int, gears: list[tuple[int, int, float]]) -> GearBodies:
    """Gear bodies of (base, follower, ratio) gears, base speed = ratio x follower speed;
    the gear loops were checked consistent with the configuration."""
    neighbours: list[list[tuple[int, float]]] = [[] for _ in range(shaft_count)]
    for base, follower, ratio in gears:
        neighbours[base].append((follower, 1.0 / ratio))
        neighbours[follower].append((base, ratio))
    body_of, factor = [-1] * shaft_count, [1.0] * shaft_count
    count = 0
    for root in range(shaft_count):
        if body_of[root] >= 0:
            continue
        body_of[root], stack = count, [root]
        while stack:
            shaft = stack.pop()
            for other, speed_ratio in neighbours[shaft]:
                if body_of[other] < 0:
                    body_of[other] = count
                    factor[other] = factor[shaft] * speed_ratio
                    stack.append(other)
        count += 1
    return GearBodies(tuple(body_of), tuple(factor), count)


class Topology:
    """The rigid groups for one set of locked clutches.

    `consistent` is False when a locked clutch would contradict the gears (the clutch named
    by `contradiction`): such a set never becomes the plant's state.
    """

    def __init__(self, locked: frozenset[int], bodies: GearBodies,
                 clutch_ends: list[tuple[int, int]], inertias: list[float],
                 dampings: list[float]):
        self.locked = locked
        self.locked_in_order = tuple(sorted(locked))
        self.unlocked_in_order = tuple(k for k in range(len(clutch_ends)) if k not in locked)
        shaft_count = len(inertias)
        body_group = [-1] * bodies.count
        body_scale = [1.0] * bodies.count  # body speed / group speed
        edges: list[list[tuple[int, int]]] = [[] for _ in range(bodies.count)]
        for k in sorted(locked):
            base, follower = clutch_ends[k]
            edges[bodies.body_of[base]].append((k, follower))
            edges[bodies.body_of[follower]].append((k, base))
        self.contradiction = -1
        groups = 0
        for root in range(bodies.count):
            if body_group[root] >= 0:
                continue
            body_group[root], stack = groups, [root]
            while stack:
                body = stack.pop()
                for k, _ in edges[body]:
                    base, follower = clutch_ends[k]
                    # Equal speeds across a locked clutch: scale_b factor_b = scale_f factor_f.
                    for here, there in ((base, follower), (follower, base)):
                        if bodies.body_of[here] != body:
                            continue
                        other = bodies.body_of[there]
                        wanted = body_scale[body] * bodies.factor[here] / bodies.factor[there]
                        if body_group[other] < 0:
                            body_group[other], body_scale[other] = groups, wanted
                            stack.append(other)
                        elif not close_ratios(body_scale[other], wanted) and (
                                self.contradiction < 0 or k < self.contradiction):
                            self.contradiction = k
            groups += 1
        self.consistent = self.contradiction < 0
        self.group_count = groups
        self.group_of = tuple(body_group[bodies.body_of[i]] for i in range(shaft_count))
        self.factor = tuple(body_scale[bodies.body_of[i]] * bodies.factor[i]
                            for i in range(shaft_count))
        inertia = [0.0] * groups
        damping = [0.0] * groups
        for i in range(shaft_count):
            inertia[self.group_of[i]] += self.factor[i] ** 2 * inertias[i]
            damping[self.group_of[i]] += self.factor[i] ** 2 * dampings[i]
        self.inertia = tuple(inertia)
        self.damping = tuple(damping)
        # (shaft, b f^2, group) of each damped shaft: its damping's work is b f^2 v (v + dv)
        # h / 2 over a step from v to v + dv with the torque at the end.
        self.damped_shafts = tuple((i, dampings[i] * self.factor[i] ** 2, self.group_of[i])
                                   for i in range(shaft_count) if dampings[i])
        # Per clutch (group, factor) of its follower and base: its slip is
        # factor_F v[group_F] - factor_B v[group_B].
        self.slip_terms = tuple((self.group_of[f], self.factor[f], self.group_of[b], self.factor[b])
                                for b, f in clutch_ends)
        # A clutch whose two shafts its group turns at one speed (their factors equal to the
        # ratio tolerance: locked, or closing a loop of gears on ratios that agree but not
        # as floats, (1 / 1.9) x 1.9 against 1) has zero slip, not a rounding error whose
        # sign turns its friction.
        self.rigid = frozenset(k for k, (group_f, factor_f, group_b, factor_b)
                               in enumerate(self.slip_terms)
                               if group_f == group_b and close_ratios(factor_f, factor_b))
        self._slip_terms_or_none = tuple(None if k in self.rigid else terms
                                         for k, terms in enumerate(self.slip_terms))
        self.members = tuple(tuple(i for i in range(shaft_count) if self.group_of[i] == g)
                             for g in range(groups))
        self.largest_factor = tuple(max(abs(self.factor[i]) for i in members)
                                    for members in self.members)
        self.load_map = (self._load_map(bodies, clutch_ends, inertias, body_group, body_scale)
                         if self.consistent else {})
        # The constraint torques in the plant's own terms: lambda_k = (the share of the
        # input torques, input_terms) + sum_g c v_g (the shaft damping) + sum_u c T_u (what
        # unlocked clutch u puts on its follower), so a step needs no torque per shaft.
        self.constraint_terms = {
            k: (self._speed_terms(coefficients, dampings),
                self._clutch_terms(dict(coefficients), clutch_ends))
            for k, coefficients in self.load_map.items()}

    def _load_map(self, bodies: GearBodies, clutch_ends: list[tuple[int, int]],
                  inertias: list[float], body_group: list[int],
                  body_scale: list[float]) -> dict[int, tuple[tuple[int, float], ...]]:
        """For each locked clutch k, the coefficients c_i of its constraint torque
        sum_i c_i tau_i in the torques tau_i on the shafts (each group accelerating as one).
        The least-squares (minimum-norm) solution of the bodies' equations of motion."""
        import numpy as np  # here: a single-clutch node never loads numpy

        shaft_count = len(inertias)
        result: dict[int, tuple[tuple[int, float], ...]] = {}
        for group in range(self.group_count):
            clutches = [k for k in sorted(self.locked)
                        if self.group_of[clutch_ends[k][0]] == group]
            if not clutches:
                continue
            group_bodies = [b for b in range(bodies.count) if body_group[b] == group]
            column = {body: n for n, body in enumerate(group_bodies)}
            # Body equations: sum_k G[k, B] lambda_k = M_B s_B a - Q_B, with Q_B the body's
            # generalised torque and a the group's acceleration.
            g = np.zeros((len(clutches), len(group_bodies)))
            for row, k in enumerate(clutches):
                base, follower = clutch_ends[k]
                g[row, column[bodies.body_of[follower]]] += bodies.factor[follower]
                g[row, column[bodies.body_of[base]]] -= bodies.factor[base]
            residual = np.zeros((len(group_bodies), shaft_count))
            for body in group_bodies:
                body_inertia = sum(bodies.factor[i] ** 2 * inertias[i]
                                   for i in range(shaft_count) if bodies.body_of[i] == body)
                for i in self.members[group]:
                    residual[column[body], i] += (body_inertia * body_scale[body]
                                                  * self.factor[i] / self.inertia[group])
                    if bodies.body_of[i] == body:
                        residual[column[body], i] -= bodies.factor[i]
            coefficients = np.linalg.pinv(g.T) @ residual
            for row, k in enumerate(clutches):
                result[k] = tuple((i, float(coefficients[row, i])) for i in self.members[group]
                                  if coefficients[row, i] != 0.0)
        return result

    def _speed_terms(self, coefficients: tuple[tuple[int, float], ...],
                     dampings: list[float]) -> tuple[tuple[int, float], ...]:
        """(group, c): the damping torque -b_i f_i v of each shaft, summed per group."""
        terms: dict[int, float] = {}
        for i, c in coefficients:
            if dampings[i]:
                group = self.group_of[i]
                terms[group] = terms.get(group, 0.0) - c * dampings[i] * self.factor[i]
        return tuple(terms.items())

    def _clutch_terms(self, coefficients: dict[int, float],
                      clutch_ends: list[tuple[int, int]]) -> tuple[tuple[int, float], ...]:
        """(unlocked clutch, c): its torque acts on its follower and, reversed, its base."""
        terms = ((k, coefficients.get(clutch_ends[k][1], 0.0)
                  - coefficients.get(clutch_ends[k][0], 0.0)) for k in self.unlocked_in_order)
        return tuple((k, c) for k, c in terms if c != 0.0)

    def input_terms(self, torques: list[float]) -> tuple[list[float], dict[int, float]]:
        """(each group's generalised torque, sum f_i tau_i over its shafts; the share of
        each locked clutch's constraint torque) of these input torques on the shafts."""
        generalised = [0.0] * self.group_count
        for group, factor, torque in zip(self.group_of, self.factor, torques, strict=True):
            generalised[group] += factor * torque
        shares = {k: math.fsum(c * torques[i] for i, c in coefficients)
                  for k, coefficients in self.load_map.items()}
        return generalised, shares

    def group_speeds(self, shaft_speeds: list[float], inertias: list[float]) -> list[float]:
        """Each group's speed from shaft speeds: the momentum-conserving projection
        v = sum f_i J_i w_i / sum f_i^2 J_i (exact for speeds already rigid in this set; for
        a lock, the speeds after the impulse that merges the groups)."""
        momentum = [0.0] * self.group_count
        for i, speed in enumerate(shaft_speeds):
            momentum[self.group_of[i]] += self.factor[i] * inertias[i] * speed
        return [p / j for p, j in zip(momentum, self.inertia, strict=True)]

    def shaft_speeds(self, group_speeds: list[float]) -> list[float]:
        return [f * group_speeds[g] for f, g in zip(self.factor, self.group_of, strict=True)]

    def implicit_inverse(self, dt_s: float, drags: list[tuple[int, float]],
                         clutch_ends: list[tuple[int, int]]
                         ) -> tuple[list[float] | None, list[list[float]] | None]:
        """(M + dt D)^-1 over the group speeds: M the group inertias, D the shaft damping
        and the viscous drag of the slipping clutches (`drags`: (clutch, coefficient)).
        Without drag it is diagonal: (its diagonal, None); else (None, the matrix)."""
        diagonal = [j + dt_s * b for j, b in zip(self.inertia, self.damping, strict=True)]
        if not drags:
            return [1.0 / d for d in diagonal], None
        import numpy as np  # here: a single-clutch node never loads numpy

        matrix = np.diag(diagonal)
        for k, drag in drags:
            slip_row = self.slip_row(clutch_ends[k])
            matrix += dt_s * drag * np.outer(slip_row, slip_row)
        return None, np.linalg.inv(matrix).tolist()

    def slips(self, group_speeds: list[float]) -> list[float]:
        """Every clutch's slip, indexed by clutch; zero for the rigid ones."""
        return [0.0 if terms is None else terms[1] * group_speeds[terms[0]]
                - terms[3] * group_speeds[terms[2]] for terms in self._slip_terms_or_none]

    def slip(self, k: int, group_speeds: list[float]) -> float:
        """Clutch k's slip (zero for a rigid one)."""
        terms = self._slip_terms_or_none[k]
        if terms is None:
            return 0.0
        group_f, factor_f, group_b, factor_b = terms
        return factor_f * group_speeds[group_f] - factor_b * group_speeds[group_b]

    def slip_row(self, ends: tuple[int, int]) -> list[float]:
        """The slip w_F - w_B of a clutch as a row over the group speeds."""
        base, follower = ends
        row = [0.0] * self.group_count
        row[self.group_of[follower]] += self.factor[follower]
        row[self.group_of[base]] -= self.factor[base]
        return row
