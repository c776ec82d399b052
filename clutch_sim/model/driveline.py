"""A driveline: shafts (inertias), cone clutches and ideal gears, stepped at a fixed rate.

Every clutch keeps the single-clutch conventions between its own base and follower shaft
(slip w = wF - wB, its torque on the follower, minus that on the base); a shaft torque is
positive along positive rotation; a gear holds base speed = ratio x follower speed.

Locked clutches and gears are constraints: the shafts they join form rigid groups
(`rigid_groups.py`) with one speed each. At each step, for the inputs held over it:

1. Decide which clutches are locked. The locked ones stay, and every engaged unlocked clutch
   within its velocity tolerance is a candidate (in name order; one that would contradict
   the gears, a DCT's second clutch on another ratio, is not: it keeps slipping, a tie-up).
   The constraint torques of that set come from the whole driveline's dynamics. While any
   exceeds its static limit, the one with the largest |torque| / limit (ties: the first by
   name) unlocks, slipping the way the unbalanced torque pushes, and the rest are solved
   again: the weaker of two clutches in a chain breaks, the stronger holds.
2. Merge the groups of newly locked clutches, one clutch at a time in name order, by the
   impulse that conserves momentum; the kinetic energy lost heats that clutch. The impulse
   passes through the other locked clutches whatever their limit; their breakaway is
   decided at the next step.
3. Integrate the group speeds: friction held over the step, shaft damping and viscous drag
   implicit (backward Euler, as the single-clutch plant). When a slipping clutch's slip
   reaches zero within the step and it can hold there, the step is split at the earliest
   such crossing (simultaneous crossings lock together, less the most overloaded while
   any cannot hold), and the rest of it runs locked.

Two shafts, one clutch and no gear is the single-clutch plant: `make_plant` steps it with
that plant's arithmetic, so its outputs are the single-clutch plant's, float for float.
"""

import math
from typing import NamedTuple

from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.parameters import Params
from clutch_sim.config.speed_constraints import GROUND
from clutch_sim.model.clutch_mode import can_hold, sign
from clutch_sim.model.cone_clutch import ClutchSample, ConeClutch
from clutch_sim.model.plant import ClutchPlant, Inputs, Sample
from clutch_sim.model.rigid_groups import Topology, gear_bodies
from clutch_sim.model.stop import StateLimitError
from clutch_sim.sim_time import time_at_step_s

SIMULTANEOUS = 1e-12  # crossings this close (fraction of a step) lock together
MAX_SPLITS = 16  # zero crossings a step is split at, at most


class ShaftSample(NamedTuple):
    angle_rad: float
    speed_rad_s: float
    effort_nm: float  # the net torque of the coupling elements (clutches, gears, planetaries,
    # springs) on the shaft; its input torque, damping and drag stay out of it
    dissipated_j: float  # by its damping and quadratic drag since the start


class SpringSample(NamedTuple):
    torque_nm: float  # on the follower (the opposite on the base), as a clutch's torque
    twist_rad: float  # phi_follower - phi_base + initial_twist
    dissipated_j: float  # by its damping since the start


class DrivelineSample(NamedTuple):
    """The outputs at one instant; shafts, clutches and springs in the order listed."""

    time_s: float
    shafts: tuple[ShaftSample, ...]
    clutches: tuple[ClutchSample, ...]
    # Each clutch's viscous drag work since the start (its heat leaves it out).
    clutch_drag_dissipated_j: tuple[float, ...]
    springs: tuple[SpringSample, ...] = ()

    def named_values(self, shaft_names: list[str], clutch_names: list[str],
                     spring_names: list[str] = ()):
        """(name, value) of every output, e.g. ('engine.speed', 150.0)."""
        yield "time", self.time_s
        for name, shaft in zip(shaft_names, self.shafts, strict=True):
            for field, value in zip(ShaftSample._fields, shaft, strict=True):
                yield f"{name}.{field}", value
        for name, clutch, drag_j in zip(clutch_names, self.clutches,
                                        self.clutch_drag_dissipated_j, strict=True):
            for field, value in zip(ClutchSample._fields, clutch, strict=True):
                yield f"{name}.{field}", value
            yield f"{name}.drag_dissipated_j", drag_j
        for name, spring in zip(spring_names, self.springs, strict=True):
            for field, value in zip(SpringSample._fields, spring, strict=True):
                yield f"{name}.{field}", value


def clutch_command_kinds(clutch_params: Params) -> tuple[str, ...]:
    """A clutch's inputs in order: its normal and shift force, and its actuator model's
    command if it has one."""
    actuator = actuator_command(clutch_params)
    return ("normal_force", "shift_force", *((actuator,) if actuator else ()))


def command_names(params: Params) -> list[str]:
    """A driveline's inputs in order: each clutch's (clutch_command_kinds), each shaft's
    torque (as listed)."""
    driveline = params.driveline
    return ([f"{c.name}/{kind}" for c in driveline.clutches
             for kind in clutch_command_kinds(c.params)]
            + [f"{s.name}/torque" for s in driveline.shafts])


class _Decision(NamedTuple):
    locked: frozenset[int]
    directions: list[float]  # slip sign each unlocked clutch's kinetic torque opposes
    forces_n: list[float]
    kinetic_nm: list[float]
    static_nm: list[float]
    # Tie-up clutches holding their group at rest: clutch -> its static torque (follower).
    holding_nm: dict[int, float]


class DrivelinePlant:
    """The driveline of shafts, cone clutches and ideal gears, on rigid groups of one speed
    each. Shafts, clutches and gears are held sorted by name (the order everything is
    assembled in); inputs and outputs use the listed order."""

    HOUSINGS = 0  # pinned shafts after the listed ones: the general solver's ground
    # Slots: the step reads these attributes hundreds of times; as a dict of more than 30
    # keys, CPython stops sharing its keys and every read slows (5 % of the step measured).
    __slots__ = ("params", "step_rate_hz", "dt_s", "steps", "shaft_names", "clutch_names",
                 "spring_names", "_listed_shafts", "_listed_clutches", "_ends", "clutches",
                 "_one_way", "_bodies", "_angles", "_shaft_dissipated_j", "_drag_dissipated_j",
                 "_holding", "_inertias", "_dampings", "_max_speed_rad_s",
                 "_automatic_faults", "_dragged", "_topologies", "_inverses", "_input_terms_of",
                 "_topology", "_speeds", "_w", "_slips", "_input_slots", "_input_names",
                 "inputs", "_torques_nm", "_shift_forces_n")

    def __init__(self, params: Params, start_steps: int = 0):
        self.params = params
        driveline = params.driveline
        self.step_rate_hz = params["sim.step_rate"]
        self.dt_s = 1.0 / self.step_rate_hz
        self.steps = start_steps
        shafts = sorted(driveline.shafts, key=lambda s: s.name)
        index = {shaft.name: i for i, shaft in enumerate(shafts)}
        index[GROUND] = len(shafts)  # a shaft only where HOUSINGS gives it one
        self.shaft_names = [shaft.name for shaft in driveline.shafts]
        self.clutch_names = [clutch.name for clutch in driveline.clutches]
        self.spring_names: list[str] = []  # TransmissionPlant's have springs
        self._listed_shafts = [index[name] for name in self.shaft_names]
        clutches = sorted(driveline.clutches, key=lambda c: c.name)
        clutch_index = {clutch.name: k for k, clutch in enumerate(clutches)}
        self._listed_clutches = [clutch_index[name] for name in self.clutch_names]
        self._ends = [(index[c.base], index[c.follower]) for c in clutches]
        self.clutches = [ConeClutch(c.params, self.dt_s, self.time_s) for c in clutches]
        self._one_way = [c.one_way for c in clutches]
        self._prepare_constraints(driveline, index)
        self._angles = [0.0] * (len(shafts) + self.HOUSINGS)
        self._shaft_dissipated_j = [0.0] * len(self._angles)
        self._drag_dissipated_j = [0.0] * len(clutches)
        self._holding: set[int] = set()  # tie-up clutches holding their group at rest
        speeds = [shaft.initial_speed_rad_s for shaft in shafts] + [0.0] * self.HOUSINGS
        self._configure(params)
        self._topology = self._topology_for(
            frozenset(k for k, clutch in enumerate(self.clutches) if clutch.locked))
        self._set_group_speeds(self._topology.group_speeds(speeds, self._inertias))
        # Input k of the listed order -> (what, sorted index).
        self._input_slots = ([(what, clutch_index[c.name]) for c in driveline.clutches
                              for what in clutch_command_kinds(c.params)]
                             + [("torque", index[name]) for name in self.shaft_names])
        self._input_names = command_names(params)
        self.inputs: tuple[float, ...] | None = None
        self._torques_nm: list[float] = []
        self.set_inputs(tuple(0.0 if what != "torque" else shafts[i].torque_nm
                              for what, i in self._input_slots))
        for clutch in self.clutches:
            clutch.faults.update(self.time_s, clutch.temperature_k)

    def _prepare_constraints(self, driveline, index: dict[str, int]) -> None:
        """What every locked set's topology is built from: the gear bodies."""
        self._bodies = gear_bodies(len(driveline.shafts), sorted(
            (index[g.base], index[g.follower], g.ratio) for g in driveline.gears))

    def _configure(self, params: Params) -> None:
        shafts = sorted(params.driveline.shafts, key=lambda s: s.name)
        housings = [0.0] * self.HOUSINGS
        self._inertias = [shaft.inertia_kg_m2 for shaft in shafts] + housings
        self._dampings = [shaft.damping_nm_s_rad for shaft in shafts] + housings
        self._max_speed_rad_s = params["limits.max_speed"]
        self._automatic_faults = [clutch for clutch in self.clutches if clutch.faults.automatic]
        self._dragged = [(k, clutch._drag_nm_s) for k, clutch in enumerate(self.clutches)
                         if clutch._drag_nm_s]  # clutches with viscous drag
        self._topologies: dict[frozenset[int], Topology] = {}
        self._inverses: dict[frozenset[int], tuple] = {}  # Topology.implicit_inverse's
        self._input_terms_of: dict[frozenset[int], tuple] = {}  # under the current inputs

    def apply_live_parameters(self, params: Params) -> None:
        """New validated parameters (the same graph) from the next step, keeping the state:
        the group speeds as they are, since what a group speed is depends on the graph only
        (a projection through the new inertias would move them by rounding)."""
        self.params = params
        clutches = sorted(params.driveline.clutches, key=lambda c: c.name)
        for k, (clutch, spec) in enumerate(zip(self.clutches, clutches, strict=True)):
            clutch.apply_clutch_parameters(spec.params, self._normal_force_command(k))
        self._configure(params)  # after the clutches': it reads their faults and drag
        self._topology = self._topology_for(self._topology.locked)
        self._set_group_speeds(self._speeds)

    @property
    def time_s(self) -> float:
        return time_at_step_s(self.steps, self.step_rate_hz)

    def set_inputs(self, inputs: tuple[float, ...]) -> None:
        """Commands for the coming steps in command order; every value must be finite."""
        if inputs is self.inputs:
            return
        for name, value in zip(self._input_names, inputs, strict=True):
            if not math.isfinite(value):
                raise ValueError(f"input {name} must be finite, got {value}")
        self.inputs = inputs
        torques_nm = [0.0] * len(self._inertias)
        self._shift_forces_n = [0.0] * len(self.clutches)
        for (what, i), value in zip(self._input_slots, inputs, strict=True):
            if what == "torque":
                torques_nm[i] = value
            elif what == "shift_force":
                self._shift_forces_n[i] = value
            elif what == "normal_force":
                self.clutches[i].set_normal_force_command(value)
            else:
                self.clutches[i].set_actuator_command(value)
        if torques_nm != self._torques_nm:
            self._torques_nm = torques_nm
            self._input_terms_of.clear()

    def _normal_force_command(self, k: int) -> float:
        slot = self._input_slots.index(("normal_force", k))
        return self.inputs[slot]

    def _named_clutches(self, clutch: str) -> list[tuple[str, ConeClutch]]:
        """(name, clutch) of the one named, or of every clutch for ''."""
        named = [(self.clutch_names[listed], self.clutches[k])
                 for listed, k in enumerate(self._listed_clutches)]
        return [(name, c) for name, c in named if not clutch or name == clutch]

    def actuator_command(self, clutch: str) -> str:
        """The input the actuator of `clutch` commands: its normal force or shift force."""
        ((_, named),) = self._named_clutches(clutch)
        return f"{clutch}/{named.actuator_kind}"

    def actuator_speeds_m_s(self) -> tuple[float, ...]:
        """Each clutch's actuator speed (its actuator model's, else its shift linkage's), as
        listed."""
        return tuple(named.linkage.velocity_m_s if named.actuator is None
                     else named.actuator.speed_m_s for _, named in self._named_clutches(""))

    def actuator_samples(self) -> tuple:
        """Each clutch's actuator model outputs (None for an ideal actuator), as listed."""
        return tuple(None if named.actuator is None else named.actuator.sample()
                     for _, named in self._named_clutches(""))

    def fault_refusal(self, clutch: str = "") -> str:
        """Why an external fault trigger of `clutch` ('' for every clutch whose fault is
        enabled) would be refused now ('' if one would fire)."""
        refusals = [(name, c.faults.refusal()) for name, c in self._named_clutches(clutch)]
        if not refusals:
            return f"no clutch '{clutch}' in this driveline"
        if any(not refusal for _, refusal in refusals):
            return ""
        if clutch:
            return refusals[0][1]
        return "no clutch can take a fault: " + "; ".join(
            f"{name}: {refusal}" for name, refusal in refusals)

    def trigger_fault(self, clutch: str = "") -> str:
        """External trigger of `clutch`, or of every clutch whose fault is enabled and not
        yet active ('')."""
        refusal = self.fault_refusal(clutch)
        for _, named in self._named_clutches(clutch):
            if not named.faults.refusal():
                named.faults.trigger(self.time_s)
        return refusal

    def reset_fault(self, clutch: str = "") -> None:
        for _, named in self._named_clutches(clutch):
            named.reset_fault()

    def advance(self, steps: int) -> None:
        for _ in range(steps):
            self._step()

    # -- rigid groups -----------------------------------------------------------------

    def _topology_for(self, locked: frozenset[int]) -> Topology:
        topology = self._topologies.get(locked)
        if topology is None:
            topology = Topology(locked, self._bodies, self._ends, self._inertias,
                                self._dampings)
            self._topologies[locked] = topology
        return topology

    def _set_group_speeds(self, group_speeds: list[float]) -> None:
        """The state's group speeds; the shaft speeds and slips follow when first asked."""
        self._speeds = group_speeds
        self._w: list[float] | None = None
        self._slips: list[float] | None = None

    def _shaft_speeds(self) -> list[float]:
        """Shaft speeds in sorted order (do not modify)."""
        if self._w is None:
            self._w = self._topology.shaft_speeds(self._speeds)
        return self._w

    def _current_slips(self) -> list[float]:
        """Every clutch's slip now, indexed by clutch (do not modify)."""
        if self._slips is None:
            self._slips = self._topology.slips(self._speeds)
        return self._slips

    def _input_terms(self, topology: Topology) -> tuple[list[float], dict[int, float]]:
        """Topology.input_terms of the current input torques, once per topology."""
        terms = self._input_terms_of.get(topology.locked)
        if terms is None:
            terms = self._input_terms_of[topology.locked] = topology.input_terms(
                self._torques_nm)
        return terms

    def _shaft_torques(self, shaft_speeds: list[float], decision: _Decision,
                       unlocked: tuple[int, ...]) -> list[float]:
        """Torque on each shaft: its input, its damping, and the friction and drag of the
        `unlocked` clutches."""
        torques = [t - b * w for t, b, w in
                   zip(self._torques_nm, self._dampings, shaft_speeds, strict=True)]
        slips = [shaft_speeds[follower] - shaft_speeds[base] for base, follower in self._ends]
        clutch_torques = self._unlocked_torques(unlocked, slips, decision)
        for k in unlocked:
            base, follower = self._ends[k]
            torques[follower] += clutch_torques[k]
            torques[base] -= clutch_torques[k]
        return torques

    def _unlocked_torques(self, unlocked: tuple[int, ...], slips: list[float],
                          decision: _Decision) -> list[float]:
        """The torque each `unlocked` clutch puts on its follower at these slips, indexed by
        clutch (zero for the others): a tie-up's holding torque, or the kinetic torque
        against its slip direction and the viscous drag."""
        torques = [0.0] * len(self.clutches)
        holding, directions, kinetic = (decision.holding_nm, decision.directions,
                                        decision.kinetic_nm)
        clutches = self.clutches
        for k in unlocked:
            holding_nm = holding.get(k)
            torques[k] = (-directions[k] * kinetic[k] - clutches[k]._drag_nm_s * slips[k]
                          if holding_nm is None else holding_nm)
        return torques

    def _constraint_torques(self, topology: Topology, group_speeds: list[float],
                            slips: list[float], decision: _Decision) -> dict[int, float]:
        """Each locked clutch's torque on its follower at these group speeds and slips
        (Topology.constraint_terms)."""
        constraint = dict(self._input_terms(topology)[1])  # the inputs' share, then the rest
        unlocked_nm = self._unlocked_torques(topology.unlocked_in_order, slips, decision)
        for k, (speed_terms, clutch_terms) in topology.constraint_terms.items():
            torque_nm = constraint[k]
            for group, c in speed_terms:
                torque_nm += c * group_speeds[group]
            for u, c in clutch_terms:
                torque_nm += c * unlocked_nm[u]
            constraint[k] = torque_nm
        return constraint

    # -- one step ---------------------------------------------------------------------

    def _decide(self) -> _Decision:
        current = self._topology
        slips = self._current_slips()
        locked = current.locked
        directions, forces, kinetic, static, candidates = [], [], [], [], []
        at_rest = False  # an engaged, unlocked clutch at exactly zero slip
        for k, (clutch, slip) in enumerate(zip(self.clutches, slips, strict=True)):
            force_n, kinetic_nm, static_nm = clutch._contact(abs(slip))
            directions.append(1.0 if slip > 0.0 else (-1.0 if slip < 0.0 else 0.0))
            forces.append(force_n)
            kinetic.append(kinetic_nm)
            static.append(static_nm)
            if k not in locked:
                # The clutch locks within its velocity tolerance; a one-way clutch's freewheel
                # (as the Modelica one's) only at zero slip: a crossing, or standing there.
                if ((abs(slip) < clutch._tolerance_rad_s
                        and (kinetic_nm > 0.0 or clutch.faults.blocks_unlock))
                        or (slip == 0.0 and self._one_way[k])):
                    candidates.append(k)
                at_rest = at_rest or (slip == 0.0 and kinetic_nm > 0.0)
        decision = _Decision(current.locked, directions, forces, kinetic, static, {})
        if candidates or current.locked:
            locked = self._settle_locks(decision, slips, candidates)
            if locked is not current.locked:
                decision = decision._replace(locked=locked)
        if self._holding:
            self._settle_holds(decision)
        if at_rest:
            self._direct_stuck_slips(decision, slips)
        return decision

    def _settle_holds(self, decision: _Decision) -> None:
        """Tie-up clutches keep holding their group at rest while their static friction can
        (the group's speed exactly zero, the clutch engaged); the others let go and slip the
        way the driveline pushes (set by _direct_stuck_slips, their slip being zero)."""
        topology = self._topology_for(decision.locked)
        speeds = self._merged_speeds(topology)
        for k in sorted(self._holding):
            torque_nm = self._holding_torque(k, topology, speeds, decision)
            if torque_nm is None:
                self._holding.discard(k)
            else:
                decision.holding_nm[k] = torque_nm

    def _holding_torque(self, k: int, topology: Topology, group_speeds: list[float],
                        decision: _Decision) -> float | None:
        """The torque tie-up clutch k must put on its follower to hold its group at rest, or
        None when it cannot: its shafts not in one group on contradicting ratios, the group
        not at rest, or the torque beyond its static limit. At rest its slip is zero, so
        the group's generalised torque Q (damping none) must be balanced:
        Q + torque (factor_F - factor_B) = 0."""
        group_f, factor_f, group_b, factor_b = topology.slip_terms[k]
        if (group_f != group_b or factor_f == factor_b or group_speeds[group_f] != 0.0
                or not (decision.kinetic_nm[k] > 0.0
                        or self.clutches[k].faults.blocks_unlock)):
            return None
        torques = self._shaft_torques(topology.shaft_speeds(group_speeds), decision,
                                      tuple(u for u in topology.unlocked_in_order if u != k))
        generalised = sum(topology.factor[i] * torques[i] for i in topology.members[group_f])
        torque_nm = -generalised / (factor_f - factor_b)
        if not can_hold(True, torque_nm, decision.static_nm[k],
                        self.clutches[k].faults.blocks_unlock):
            return None
        return torque_nm

    def _settle_locks(self, decision: _Decision, slips: list[float],
                      candidates: list[int]) -> frozenset[int]:
        """The locked set of the coming step: the locked clutches and the candidates that
        keep it consistent, less those that break away (most overloaded first). Sets the
        slip direction of each clutch that breaks away at zero slip."""
        current = self._topology
        if not candidates:  # the usual step: the same set, if it still holds
            torques = self._constraint_torques(current, self._speeds, slips, decision)
            if self._most_overloaded(current.locked_in_order, torques, decision) < 0:
                return current.locked
        locked = set(current.locked)
        for k in candidates:
            if self._topology_for(frozenset(locked | {k})).consistent:
                locked.add(k)
        while True:
            topology = self._topology_for(frozenset(locked))
            merged = self._merged_speeds(topology)
            torques = self._constraint_torques(topology, merged, topology.slips(merged),
                                               decision)
            worst = self._most_overloaded(topology.locked_in_order, torques, decision)
            if worst < 0:
                break
            locked.discard(worst)
            if slips[worst] == 0.0:
                decision.directions[worst] = -sign(torques[worst])
        for k in locked:
            decision.directions[k] = 0.0
        return topology.locked

    def _most_overloaded(self, locked: list[int] | tuple[int, ...], torques: dict[int, float],
                         decision: _Decision) -> int:
        """The clutch of `locked` (in name order) with the largest |constraint torque| /
        static limit among those that cannot hold (ties: the first by name), or -1 when all
        hold."""
        worst, worst_ratio = -1, 0.0
        for k in locked:
            static_nm = decision.static_nm[k]
            if can_hold(decision.kinetic_nm[k] > 0.0, torques[k], static_nm,
                        self.clutches[k].faults.blocks_unlock, self._one_way[k]):
                continue
            ratio = abs(torques[k]) / static_nm if static_nm > 0.0 else math.inf
            if worst < 0 or ratio > worst_ratio:
                worst, worst_ratio = k, ratio
        return worst

    def _merged_speeds(self, topology: Topology) -> list[float]:
        """Group speeds of `topology` after the impulse that makes the current speeds rigid
        in it (the current speeds when it is the current topology)."""
        if topology is self._topology:
            return self._speeds
        return topology.group_speeds(self._shaft_speeds(), self._inertias)

    def _direct_stuck_slips(self, decision: _Decision, slips: list[float]) -> None:
        """An engaged clutch at exactly zero slip that cannot lock (a tie-up at standstill)
        opposes the slip the rest of the driveline drives: the sign of its slip's
        acceleration with it free."""
        pending = [k for k, slip in enumerate(slips) if slip == 0.0
                   and k not in decision.locked and k not in decision.holding_nm
                   and decision.directions[k] == 0.0 and decision.kinetic_nm[k] > 0.0]
        if not pending:
            return
        topology = self._topology_for(decision.locked)
        accelerations = self._group_accelerations(
            topology, self._shaft_torques(topology.shaft_speeds(self._merged_speeds(topology)),
                                          decision, topology.unlocked_in_order))
        for k in pending:
            decision.directions[k] = sign(topology.slip(k, accelerations))

    def _step(self) -> None:
        decision = self._decide()
        if decision.locked is not self._topology.locked:  # a cached topology's own set
            self._change_locks(decision.locked)
            self._redirect_slips(decision)  # the merge's impulse may turn a small slip
        work_j = [0.0] * len(self.clutches)
        self._integrate(decision, work_j)
        dt = self.dt_s
        within_limits = True
        for clutch, clutch_work_j, shift_force_n in zip(self.clutches, work_j,
                                                        self._shift_forces_n, strict=True):
            within_limits = clutch._step_thermal(clutch_work_j, dt) and within_limits
            if clutch.conserving_port:
                clutch.linkage.step(shift_force_n, dt)
            elif clutch.actuator is not None:
                clutch.step_actuator()
        self.steps += 1
        max_speed = self._max_speed_rad_s
        # |f v| of a group's fastest shaft is |f| |v| exactly: no shaft speed is needed.
        for speed, factor in zip(self._speeds, self._topology.largest_factor, strict=True):
            within_limits = within_limits and abs(speed) * factor <= max_speed  # NaN: false
        if not within_limits:
            raise StateLimitError(self._limit_breach())
        for clutch in self._automatic_faults:
            clutch.faults.update(self.time_s, clutch.temperature_k)

    def _limit_breach(self) -> str:
        speeds = self._shaft_speeds()
        for listed, i in enumerate(self._listed_shafts):
            if not abs(speeds[i]) <= self._max_speed_rad_s:
                return (f"shaft {self.shaft_names[listed]} speed {speeds[i]} rad/s is beyond "
                        f"limits.max_speed ({self._max_speed_rad_s:g} rad/s)")
        for listed, k in enumerate(self._listed_clutches):
            clutch = self.clutches[k]
            if not clutch._temperature_within_limit():
                return (f"clutch {self.clutch_names[listed]} temperature "
                        f"{clutch.temperature_k} K is beyond limits.max_temperature "
                        f"({clutch._max_temperature_k:g} K)")
        return "state beyond its limits"

    def _change_locks(self, locked: frozenset[int]) -> None:
        """Unlock what the decision unlocked (speeds carry on), then lock the new ones one
        at a time in name order, each merge's kinetic energy loss heating that clutch."""
        shaft_speeds = self._shaft_speeds()
        kept = self._topology.locked & locked
        for k in self._topology.locked - locked:
            self.clutches[k].locked = False
        self._topology = self._topology_for(kept)
        for k in sorted(locked - kept):
            shaft_speeds = self._lock(k, shaft_speeds)
        self._set_group_speeds(self._topology.group_speeds(shaft_speeds, self._inertias))

    def _redirect_slips(self, decision: _Decision, passing=()) -> None:
        """After a merge within the step, each slipping clutch's friction opposes its slip
        as it now is (the impulse may have turned a small slip the other way); except for
        those `passing` through zero at the split, whose friction has turned already."""
        topology = self._topology
        for k in topology.unlocked_in_order:
            if k in passing:
                continue
            slip = topology.slip(k, self._speeds)
            if slip * decision.directions[k] < 0.0 or (slip and not decision.directions[k]):
                decision.directions[k] = 1.0 if slip > 0.0 else -1.0

    def _lock(self, k: int, shaft_speeds: list[float]) -> list[float]:
        topology = self._topology_for(self._topology.locked | {k})
        merged = topology.shaft_speeds(topology.group_speeds(shaft_speeds, self._inertias))
        lost_j = 0.5 * sum(j * (w * w - m * m) for j, w, m in
                           zip(self._inertias, shaft_speeds, merged, strict=True))
        self.clutches[k]._add_heat(max(0.0, lost_j))
        self.clutches[k].locked = True
        self._topology = topology
        return merged

    def _integrate(self, decision: _Decision, work_j: list[float]) -> None:
        """Advance one step, split where a slip reaches zero (a lock, a tie-up coming to
        rest, or friction turning with a slip that passes through)."""
        remaining = 1.0
        for _ in range(MAX_SPLITS):
            motion = self._motion(decision, remaining)
            topology, _, speeds, change, _, _, old_slips, new_slips = motion
            split = self._lock_crossing(decision, topology, speeds, change, old_slips,
                                        new_slips)
            if split is None:
                break
            fraction, locking, holding, passing, crossing_speeds = split
            self._advance(decision, self._part_to_crossing(
                decision, motion, remaining, fraction, crossing_speeds, holding), work_j,
                to_crossing=True)
            for k, direction in passing.items():  # from the crossing on
                decision.directions[k] = direction
            for k, torque_nm in holding.items():  # and stays there while it holds
                decision.holding_nm[k] = torque_nm
                decision.directions[k] = 0.0
                self._holding.add(k)
            shaft_speeds = self._shaft_speeds()
            for k in locking:
                shaft_speeds = self._lock(k, shaft_speeds)
            self._set_group_speeds(self._topology.group_speeds(shaft_speeds, self._inertias))
            self._redirect_slips(decision, passing)
            remaining *= 1.0 - fraction
        else:  # more crossings than that in one step: the rest of it without another split
            motion = self._motion(decision, remaining)
        self._advance(decision, motion, work_j)

    def _part_to_crossing(self, decision: _Decision, motion: tuple, remaining: float,
                          fraction: float, crossing_speeds: list[float],
                          holding: dict[int, float]) -> tuple:
        """The motion up to a crossing at `fraction` of `motion`: its speeds interpolated
        there (the friction is constant over the step, so they are the step's own to first
        order), a tie-up's group brought to rest."""
        topology, h, speeds, change, _, slipping, old_slips, _ = motion
        for k in holding:  # the group comes to rest there
            crossing_speeds[topology.slip_terms[k][0]] = 0.0
        return (topology, fraction * h, speeds, change, crossing_speeds, slipping, old_slips,
                topology.slips(crossing_speeds))

    def _advance(self, decision: _Decision, motion: tuple, work_j: list[float],
                 to_crossing: bool = False) -> None:
        """Take the state to the end of `motion`: its speeds; the angles (as the single-clutch
        plant: trapezoidal up to a crossing, backward Euler to the end of a step), the
        damping's work (its torque at the end speed over the mean speed) and the friction
        work over it."""
        topology, h, speeds, _, new_speeds, slipping, old_slips, new_slips = motion
        half_h = 0.5 * h
        factor, group_of = topology.factor, topology.group_of
        if to_crossing:
            self._angles = [angle + half_h * (f * speeds[g] + f * new_speeds[g])
                            for angle, f, g in zip(self._angles, factor, group_of, strict=True)]
        else:
            self._angles = [angle + h * (f * new_speeds[g]) for angle, f, g
                            in zip(self._angles, factor, group_of, strict=True)]
        dissipated = self._shaft_dissipated_j
        for i, coefficient, g in topology.damped_shafts:
            end = new_speeds[g]
            dissipated[i] += half_h * coefficient * end * (speeds[g] + end)
        self._add_work(decision, slipping, old_slips, new_slips, h, work_j)
        self._speeds, self._w, self._slips = new_speeds, None, new_slips

    def _motion(self, decision: _Decision, remaining: float) -> tuple:
        """The rest of the step (`remaining` of it) as the current topology would move:
        (topology, h, group speeds, their change, new speeds, the slipping clutches, the
        slips before and after, indexed by clutch)."""
        topology = self._topology
        h = remaining * self.dt_s
        speeds, slips = self._speeds, self._current_slips()
        change = self._speed_change(topology, decision, slips, h, remaining == 1.0)
        new_speeds = [v + dv for v, dv in zip(speeds, change, strict=True)]
        return (topology, h, speeds, change, new_speeds, topology.unlocked_in_order, slips,
                topology.slips(new_speeds))

    def _speed_change(self, topology: Topology, decision: _Decision, slips: list[float],
                      h: float, whole_step: bool) -> list[float]:
        """Backward Euler in the linear terms over h: (M + h D) dv = h (Q - D v), from the
        current speeds and their `slips`."""
        input_generalised, _ = self._input_terms(topology)
        generalised = list(input_generalised)  # then the clutches', then the damping
        holding, slip_terms = decision.holding_nm, topology.slip_terms
        unlocked_nm = self._unlocked_torques(topology.unlocked_in_order, slips, decision)
        for k in topology.unlocked_in_order:
            if k in holding:
                continue  # its group is held at rest
            group_f, factor_f, group_b, factor_b = slip_terms[k]
            generalised[group_f] += factor_f * unlocked_nm[k]
            generalised[group_b] -= factor_b * unlocked_nm[k]
        inverse = self._inverses.get(topology.locked) if whole_step else None
        if inverse is None:
            drags = [(k, self.clutches[k]._drag_nm_s) for k in topology.unlocked_in_order
                     if self.clutches[k]._drag_nm_s > 0.0]
            inverse = topology.implicit_inverse(h, drags, self._ends)
            if whole_step:
                self._inverses[topology.locked] = inverse
        diagonal, full = inverse
        damping, speeds = topology.damping, self._speeds
        if diagonal is not None:  # no drag couples the groups
            change = [h * a * (q - b * v) for a, q, b, v in
                      zip(diagonal, generalised, damping, speeds, strict=True)]
        else:
            generalised = [q - b * v for q, b, v in zip(generalised, damping, speeds,
                                                        strict=True)]
            change = [h * sum(a * q for a, q in zip(row, generalised, strict=True))
                      for row in full]
        for k in holding:  # held at rest by a tie-up clutch's static friction
            change[slip_terms[k][0]] = 0.0
        return change

    def _lock_crossing(self, decision, topology, speeds, change, old_slips, new_slips):
        """(fraction, clutches locking, tie-up clutches coming to hold at rest with their
        torques, clutches slipping on through zero with their new slip direction, group
        speeds at the crossing) of the earliest zero slip within the step, or None."""
        crossings = []
        directions = decision.directions
        for k in topology.unlocked_in_order:
            direction, slip, new_slip = directions[k], old_slips[k], new_slips[k]
            # A crossing from the side the friction opposes to the other, within the step.
            if (direction != 0.0 and direction * slip >= 0.0 and direction * new_slip <= 0.0
                    and new_slip != slip):
                crossings.append((slip / (slip - new_slip), k))
        if not crossings:
            return None
        crossings.sort()
        while crossings:
            fraction = crossings[0][0]
            simultaneous = [k for f, k in crossings if f <= fraction + SIMULTANEOUS]
            crossings = crossings[len(simultaneous):]
            at_crossing = [v + fraction * dv for v, dv in zip(speeds, change, strict=True)]
            if not self._topology_for(topology.locked | frozenset(simultaneous)).consistent:
                holding = self._holds_at_rest(simultaneous, topology, at_crossing, decision)
                if holding:
                    return fraction, [], holding, {}, at_crossing
                continue
            locking, passing = self._locks_at_crossing(simultaneous, topology, at_crossing,
                                                       decision)
            if fraction == 0.0:  # nothing to pass through: the others keep their direction
                passing = {}
            if locking or passing:
                return fraction, locking, {}, passing, at_crossing
        return None

    def _locks_at_crossing(self, simultaneous: list[int], topology: Topology,
                           at_crossing: list[float], decision: _Decision
                           ) -> tuple[list[int], dict[int, float]]:
        """Of clutches at zero slip together (a consistent set), those that lock, in name
        order, and those that slip on through zero, with their new slip direction. While any
        cannot hold, the most overloaded slips on, the way the driveline pushes it, and the
        rest are solved again, as at a breakaway: an open clutch beside one that closes
        (both reaching zero slip at once on equal ratios) does not keep it from locking."""
        locking, passing = sorted(simultaneous), {}
        trial = decision._replace(directions=list(decision.directions))
        shaft_speeds = topology.shaft_speeds(at_crossing)
        while locking:
            candidate = self._topology_for(topology.locked | frozenset(locking))
            merged = candidate.group_speeds(shaft_speeds, self._inertias)
            torques = self._constraint_torques(candidate, merged, candidate.slips(merged), trial)
            worst = self._most_overloaded(locking, torques, trial)
            if worst < 0:
                break
            locking.remove(worst)
            passing[worst] = trial.directions[worst] = -sign(torques[worst])
        return locking, passing

    def _holds_at_rest(self, crossing: list[int], topology: Topology,
                       at_crossing: list[float], decision: _Decision) -> dict[int, float]:
        """The tie-up clutches among `crossing` (zero slip on contradicting ratios: their
        group at rest) that can hold it there, with their torques; {} if any cannot."""
        at_rest = list(at_crossing)
        for k in crossing:
            at_rest[topology.slip_terms[k][0]] = 0.0
        holding = {k: self._holding_torque(k, topology, at_rest, decision) for k in crossing}
        return {} if None in holding.values() else holding

    def _add_work(self, decision, slipping, old_slips, new_slips, h, work_j) -> None:
        """Friction work tau_K x mean slip x h: the kinetic energy the friction removes; and
        the viscous drag's, its torque at the end slip over the mean slip."""
        for k in slipping:
            friction_on_base_nm = decision.directions[k] * decision.kinetic_nm[k]
            work_j[k] += max(0.0, friction_on_base_nm * 0.5 * (old_slips[k] + new_slips[k]) * h)
        for k, drag_nm_s in self._dragged:
            if k in slipping and k not in decision.holding_nm:
                self._drag_dissipated_j[k] += (drag_nm_s * new_slips[k]
                                               * 0.5 * (old_slips[k] + new_slips[k]) * h)

    # -- outputs ----------------------------------------------------------------------

    @staticmethod
    def _group_accelerations(topology: Topology, torques: list[float]) -> list[float]:
        """Each group's acceleration under these torques on its shafts (explicit)."""
        generalised = [0.0] * topology.group_count
        for i, torque in enumerate(torques):
            generalised[topology.group_of[i]] += topology.factor[i] * torque
        return [q / j for q, j in zip(generalised, topology.inertia, strict=True)]

    def _coupling_torques(self, topology: Topology, shaft_speeds: list[float],
                          decision: _Decision) -> list[float]:
        """The net torque the clutches and gears put on each shaft now:
        J_i a_i - (its input torque - its damping), with the groups accelerating as one."""
        accelerations = self._group_accelerations(
            topology, self._shaft_torques(shaft_speeds, decision, topology.unlocked_in_order))
        return [j * f * accelerations[g] - (t - b * w) for j, f, g, t, b, w in zip(
            self._inertias, topology.factor, topology.group_of, self._torques_nm,
            self._dampings, shaft_speeds, strict=True)]

    def sample(self) -> DrivelineSample:
        decision = self._decide()
        topology = self._topology
        shaft_speeds = self._shaft_speeds()
        slips = self._current_slips()
        constraint = self._constraint_torques(topology, self._speeds, slips, decision)
        unlocked_nm = self._unlocked_torques(topology.unlocked_in_order, slips, decision)
        efforts = self._coupling_torques(topology, shaft_speeds, decision)
        shafts = tuple(ShaftSample(self._angles[i], shaft_speeds[i], efforts[i],
                                   self._shaft_dissipated_j[i]) for i in self._listed_shafts)
        clutches = []
        for k in self._listed_clutches:
            clutch = self.clutches[k]
            if k in topology.locked:
                slip, torque_nm = 0.0, constraint[k]
            else:
                slip = 0.0 if k in decision.holding_nm else slips[k]
                torque_nm = unlocked_nm[k]
            clutches.append(ClutchSample(
                slip, torque_nm, decision.forces_n[k], clutch.temperature_k,
                abs(slip * decision.kinetic_nm[k]), clutch.heat_j, k in topology.locked,
                decision.kinetic_nm[k] > 0.0, clutch.faults.active,
                clutch.linkage.position_m))
        return DrivelineSample(self.time_s, shafts, tuple(clutches),
                               tuple(self._drag_dissipated_j[k] for k in self._listed_clutches))


class TwoShaftDriveline:
    """Two shafts and one clutch: the single-clutch plant's arithmetic behind the driveline's
    inputs and outputs (load torque = -follower torque, an exact negation)."""

    def __init__(self, params: Params, start_steps: int = 0):
        self.params = params
        driveline = params.driveline
        (clutch,) = driveline.clutches
        self.shaft_names = [shaft.name for shaft in driveline.shafts]
        self.clutch_names = [clutch.name]
        self.spring_names: list[str] = []
        self._base_listed_first = self.shaft_names[0] == clutch.base
        self._plant = ClutchPlant(_single_clutch_params(params), start_steps, track_losses=True)
        self.inputs: tuple[float, ...] | None = None
        shafts = {shaft.name: shaft for shaft in driveline.shafts}
        clutch_inputs = len(clutch_command_kinds(clutch.params))  # then the two torques
        first, second = clutch_inputs, clutch_inputs + 1
        self._torque_slots = (first, second) if self._base_listed_first else (second, first)
        self._actuator_slot = 2 if clutch_inputs == 3 else None
        defaults = [0.0] * (clutch_inputs + 2)
        defaults[self._torque_slots[0]] = shafts[clutch.base].torque_nm
        defaults[self._torque_slots[1]] = shafts[clutch.follower].torque_nm
        self.set_inputs(tuple(defaults))

    @property
    def steps(self) -> int:
        return self._plant.steps

    @property
    def step_rate_hz(self) -> float:
        return self._plant.step_rate_hz

    @property
    def time_s(self) -> float:
        return self._plant.time_s

    def set_inputs(self, inputs: tuple[float, ...]) -> None:
        if inputs is self.inputs:
            return
        base_slot, follower_slot = self._torque_slots
        actuator_command = 0.0 if self._actuator_slot is None else inputs[self._actuator_slot]
        self._plant.set_inputs(Inputs(inputs[0], inputs[1], inputs[base_slot],
                                      -inputs[follower_slot], actuator_command))
        self.inputs = inputs

    def apply_live_parameters(self, params: Params) -> None:
        self.params = params
        self._plant.apply_live_parameters(_single_clutch_params(params))

    def advance(self, steps: int) -> None:
        self._plant.advance(steps)

    def actuator_command(self, clutch: str) -> str:
        return f"{clutch}/{self._plant.actuator_command()}"

    def actuator_speeds_m_s(self) -> tuple[float, ...]:
        return self._plant.actuator_speeds_m_s()

    def actuator_samples(self) -> tuple:
        return self._plant.actuator_samples()

    def fault_refusal(self, clutch: str = "") -> str:
        if clutch not in ("", *self.clutch_names):
            return f"no clutch '{clutch}' in this driveline"
        return self._plant.fault_refusal()

    def trigger_fault(self, clutch: str = "") -> str:
        return self.fault_refusal(clutch) or self._plant.trigger_fault()

    def reset_fault(self, clutch: str = "") -> None:
        if clutch in ("", *self.clutch_names):
            self._plant.reset_fault()

    def sample(self) -> DrivelineSample:
        plant = self._plant
        s = plant.sample()
        base = ShaftSample(s.base_angle_rad, s.base_speed_rad_s, -s.clutch_torque_nm,
                           plant.base_dissipated_j)
        follower = ShaftSample(s.follower_angle_rad, s.follower_speed_rad_s,
                               s.clutch_torque_nm, plant.follower_dissipated_j)
        shafts = (base, follower) if self._base_listed_first else (follower, base)
        clutch = ClutchSample._make(s[-len(ClutchSample._fields):])
        return DrivelineSample(s.time_s, shafts, (clutch,), (plant.drag_dissipated_j,))


def _single_clutch_params(params: Params) -> Params:
    """The single-clutch parameter set of a two-shaft, one-clutch driveline."""
    (clutch,) = params.driveline.clutches
    shafts = {shaft.name: shaft for shaft in params.driveline.shafts}
    base, follower = shafts[clutch.base], shafts[clutch.follower]
    return clutch.params.replace({
        "plant.base_inertia": base.inertia_kg_m2,
        "plant.follower_inertia": follower.inertia_kg_m2,
        "plant.base_damping": base.damping_nm_s_rad,
        "plant.follower_damping": follower.damping_nm_s_rad,
        "plant.drive_torque": base.torque_nm,
        "plant.load_torque": -follower.torque_nm,
        "initial.base_speed": base.initial_speed_rad_s,
        "initial.follower_speed": follower.initial_speed_rad_s})


def is_two_shaft(params: Params) -> bool:
    """A plain clutch between two shafts: the single-clutch plant's arithmetic serves it."""
    driveline = params.driveline
    return (len(driveline.shafts) == 2 and len(driveline.clutches) == 1 and not driveline.gears
            and not driveline.needs_general_solver)


def make_plant(params: Params, start_steps: int = 0):
    """The plant the parameters describe: the single clutch, the two-shaft driveline on the
    single clutch's arithmetic, the driveline of rigid groups, or the general one."""
    if params.driveline is None:
        return ClutchPlant(params, start_steps)
    if is_two_shaft(params):
        return TwoShaftDriveline(params, start_steps)
    if params.driveline.needs_general_solver:
        from clutch_sim.model.transmission import TransmissionPlant  # numpy, and a cycle

        return TransmissionPlant(params, start_steps)
    return DrivelinePlant(params, start_steps)


__all__ = ["ClutchSample", "DrivelinePlant", "DrivelineSample", "Sample", "ShaftSample",
           "TwoShaftDriveline", "command_names", "make_plant"]
