"""Driveline physics against closed forms: momentum and energy at every lock, gear-coupled
locks, breakaway in a chain, the DCT tie-up, order independence, and the two-shaft driveline
equal, float for float, to the single-clutch plant on every shipped scenario."""

import math
import random

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.config.params_file import load_params
from clutch_sim.model.driveline import DrivelinePlant, TwoShaftDriveline, make_plant
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import Profile, Scenario, load_scenario
from support import CONFIG

R_EFF_M = effective_radius_m(0.150, 0.100, 12.0)  # the default cone
KS, KK = 0.35, 0.30  # default static and kinetic coefficients


def force_for_static_limit(limit_nm: float) -> float:
    return limit_nm / (KS * R_EFF_M)


def chain(**changes) -> dict:
    """Shafts a -c1-> b -c2-> c, free (no damping, no torque) unless changed."""
    return {"driveline.shafts": ["a", "b", "c"], "driveline.clutches": ["c1", "c2"],
            "shafts.a.inertia": 0.1, "shafts.b.inertia": 0.1, "shafts.c.inertia": 0.3,
            "clutches.c1.base": "a", "clutches.c1.follower": "b",
            "clutches.c2.base": "b", "clutches.c2.follower": "c", **changes}


def kinetic_energy_j(plant, sample) -> float:
    inertia = {s.name: s.inertia_kg_m2 for s in plant.params.driveline.shafts}
    return sum(0.5 * inertia[name] * shaft.speed_rad_s ** 2
               for name, shaft in zip(plant.shaft_names, sample.shafts, strict=True))


def total_heat_j(sample) -> float:
    return sum(clutch.heat_j for clutch in sample.clutches)


def test_every_lock_turns_the_kinetic_energy_lost_into_clutch_heat():
    plant = DrivelinePlant(validate(chain(**{"shafts.a.initial_speed": 300.0,
                                             "shafts.b.initial_speed": 100.0})))
    start = plant.sample()
    plant.set_inputs((900.0, 0.0, 600.0, 0.0, 0.0, 0.0, 0.0))
    locks = 0
    for _ in range(200):
        plant.advance(100)
        sample = plant.sample()
        lost_j = kinetic_energy_j(plant, start) - kinetic_energy_j(plant, sample)
        assert total_heat_j(sample) == pytest.approx(lost_j, rel=1e-9, abs=1e-9)
        locks = sum(c.locked for c in sample.clutches)
    assert locks == 2  # both locked by the end, at the momentum-conserving common speed
    common = (0.1 * 300.0 + 0.1 * 100.0) / 0.5
    assert sample.shafts[2].speed_rad_s == pytest.approx(common, rel=1e-12)


def test_a_lock_through_a_gear_reaches_the_ratio_weighted_common_speed():
    """engine -c-> input -g (input = n x output)-> output. Clutch friction is internal, so
    J_e w_e + (J_i + J_o / n^2) w_i is conserved; locked, all turn with the engine."""
    ratio, j_e, j_i, j_o = 3.5, 0.2, 0.02, 1.5
    plant = DrivelinePlant(validate({
        "driveline.shafts": ["engine", "input", "output"], "driveline.clutches": ["c"],
        "driveline.gears": ["g"],
        "shafts.engine.inertia": j_e, "shafts.engine.initial_speed": 150.0,
        "shafts.input.inertia": j_i, "shafts.input.initial_speed": 35.0,
        "shafts.output.inertia": j_o, "shafts.output.initial_speed": 10.0,
        "clutches.c.base": "engine", "clutches.c.follower": "input",
        "gears.g.base": "input", "gears.g.follower": "output", "gears.g.ratio": ratio}))
    plant.set_inputs((3000.0, 0.0, 0.0, 0.0, 0.0))
    plant.advance(20000)
    sample = plant.sample()
    reflected = j_i + j_o / ratio ** 2
    common = (j_e * 150.0 + reflected * 35.0) / (j_e + reflected)
    engine, geared_input, output = (s.speed_rad_s for s in sample.shafts)
    assert sample.clutches[0].locked
    assert engine == pytest.approx(common, rel=1e-12)
    assert geared_input == pytest.approx(common, rel=1e-12)
    assert output == pytest.approx(common / ratio, rel=1e-12)
    lost_j = (0.5 * (j_e * 150.0 ** 2 + reflected * 35.0 ** 2)
              - 0.5 * (j_e + reflected) * common ** 2)
    assert sample.clutches[0].heat_j == pytest.approx(lost_j, rel=1e-9)


def test_of_two_locked_clutches_in_a_chain_the_weaker_breaks_away():
    """Torque T on a, -T on c, all locked at rest, equal inertias of a and b: each clutch
    carries T. c1 can hold 0.8 T, c2 0.5 T: both are over their limit, c2 the most, so c2
    unlocks alone (c falls behind: negative slip); with c2 slipping at its kinetic torque
    K2, c1 carries (T + K2) / 2 < 0.8 T and holds."""
    torque_nm = 100.0
    plant = DrivelinePlant(validate(chain(**{
        "shafts.a.torque": torque_nm, "shafts.c.torque": -torque_nm,
        "clutches.c1.initial.locked": True, "clutches.c2.initial.locked": True})))
    f1, f2 = force_for_static_limit(0.8 * torque_nm), force_for_static_limit(0.5 * torque_nm)
    plant.set_inputs((f1, 0.0, f2, 0.0, torque_nm, 0.0, -torque_nm))
    plant.advance(1)
    c1, c2 = plant.sample().clutches
    kinetic_2 = KK * f2 * R_EFF_M
    assert c1.locked and not c2.locked
    assert c2.slip_rad_s < 0.0  # in the direction the unbalanced torque pushes
    assert c2.clutch_torque_nm == pytest.approx(kinetic_2, rel=1e-12)  # opposes the slip
    assert c1.clutch_torque_nm == pytest.approx((torque_nm + kinetic_2) / 2, rel=1e-12)
    plant.advance(100)
    c1, c2 = plant.sample().clutches
    assert c1.locked and c2.slip_rad_s < 0.0  # the slip grows the way friction opposes


def dct(**changes) -> dict:
    """The shipped DCT with no damping and no torques: engine -c1-> odd -g1 (3.5)-> output,
    engine -c2-> even -g2 (2.0)-> output."""
    values = load_params(CONFIG / "drivelines/dct.yaml").to_dict()
    values = {k: v for k, v in values.items()
              if k.startswith(("driveline.", "shafts.", "clutches.", "gears."))}
    values.update({"shafts.engine.damping": 0.0, "shafts.output.damping": 0.0,
                   "shafts.engine.initial_speed": 105.0, "shafts.output.initial_speed": 30.0,
                   "shafts.odd.initial_speed": 105.0, "shafts.even.initial_speed": 60.0,
                   "clutches.c1.initial.locked": True})
    values.update(changes)
    return values


def test_a_dct_with_both_clutches_closed_on_different_ratios_ties_up():
    """c1 is locked, so every shaft is one rigid group with the engine; c2 cannot lock (the
    gears want even = 2/3.5 x engine) and slips at its kinetic torque K2, heating at
    K2 |slip| and decelerating the group at K2 (1 - 2/3.5) / J_reflected."""
    plant = DrivelinePlant(validate(dct()))
    force_n = 2000.0
    plant.set_inputs((force_n, 0.0, force_n, 0.0, 0.0, 0.0, 0.0, 0.0))
    start = plant.sample()
    kinetic_nm = KK * force_n * R_EFF_M
    even_factor = 2.0 / 3.5  # even speed / engine speed in the group
    inertia = 0.2 + 0.02 + 0.02 * even_factor ** 2 + 1.5 / 3.5 ** 2
    deceleration = kinetic_nm * (1.0 - even_factor) / inertia
    plant.advance(1000)  # 0.1 s
    sample = plant.sample()
    c1, c2 = sample.clutches
    engine = sample.shafts[0].speed_rad_s
    assert c1.locked and not c2.locked
    assert engine == pytest.approx(105.0 - deceleration * 0.1, rel=1e-9)
    assert c2.slip_rad_s == pytest.approx((even_factor - 1.0) * engine, rel=1e-12)
    assert c2.clutch_torque_nm == pytest.approx(kinetic_nm, rel=1e-12)
    assert c2.power_w == pytest.approx(kinetic_nm * abs(c2.slip_rad_s), rel=1e-12)
    lost_j = kinetic_energy_j(plant, start) - kinetic_energy_j(plant, sample)
    assert c2.heat_j == pytest.approx(lost_j, rel=1e-9)
    assert c1.heat_j == 0.0


def test_a_fault_that_blocks_power_drops_a_slipping_clutchs_torque_under_a_held_command():
    """The fixed friction model keeps its limits between command changes: a fault that
    cannot transmit power, fired and reset while the command stays, must still take the
    kinetic torque to zero and back (and a new command must still reach it)."""
    plant = DrivelinePlant(validate(chain(**{
        "shafts.a.initial_speed": 100.0, "faults.enabled": True,
        "faults.behavior": "cannot_transmit_power", "faults.trigger": "external"})))
    force_n = 500.0
    plant.set_inputs((force_n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    plant.advance(10)
    kinetic_nm = KK * force_n * R_EFF_M
    assert abs(plant.sample().clutches[0].clutch_torque_nm) == pytest.approx(kinetic_nm)
    assert plant.trigger_fault("c1") == ""
    speeds = [shaft.speed_rad_s for shaft in plant.sample().shafts]
    plant.advance(10)
    faulted = plant.sample()
    assert faulted.clutches[0].clutch_torque_nm == 0.0 and not faulted.clutches[0].engaged
    assert [shaft.speed_rad_s for shaft in faulted.shafts] == speeds  # nothing drives them
    plant.reset_fault("c1")
    plant.advance(1)
    assert abs(plant.sample().clutches[0].clutch_torque_nm) == pytest.approx(kinetic_nm)
    plant.set_inputs((2.0 * force_n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    plant.advance(1)
    assert abs(plant.sample().clutches[0].clutch_torque_nm) == pytest.approx(2.0 * kinetic_nm)


def test_an_open_clutch_reaching_zero_slip_beside_a_closing_one_does_not_keep_it_from_locking():
    """engine -c1-> a and engine -c2-> b, a and b both geared 2:1 to out: the two slips are
    equal, so both reach zero at one instant. c1 is closed and can hold, c2 is open: c1 locks
    there and c2 slips on (at zero slip, carrying nothing). Then every shaft turns with the
    engine, out at half its speed, and c1 carries the torque that makes a, b and out
    accelerate with it: tau = J_R alpha - Q_R, with J_R = sum f^2 J and Q_R = sum f (t - b w)
    over them (f: speed / engine speed) and alpha the whole body's acceleration."""
    inertia = {"engine": 0.2, "a": 0.02, "b": 0.03, "out": 1.2}
    damping = {"engine": 0.01, "a": 0.002, "b": 0.0, "out": 0.3}
    torque = {"engine": 30.0, "a": 0.0, "b": 0.0, "out": -5.0}
    factor = {"engine": 1.0, "a": 1.0, "b": 1.0, "out": 0.5}
    params = validate({
        "driveline.shafts": list(inertia), "driveline.clutches": ["c1", "c2"],
        "driveline.gears": ["g1", "g2"],
        **{f"shafts.{name}.inertia": value for name, value in inertia.items()},
        **{f"shafts.{name}.damping": value for name, value in damping.items()},
        "shafts.engine.initial_speed": 120.0, "shafts.a.initial_speed": 20.0,
        "shafts.b.initial_speed": 20.0, "shafts.out.initial_speed": 10.0,
        "clutches.c1.base": "engine", "clutches.c1.follower": "a",
        "clutches.c2.base": "engine", "clutches.c2.follower": "b",
        "gears.g1.base": "a", "gears.g1.follower": "out", "gears.g1.ratio": 2.0,
        "gears.g2.base": "b", "gears.g2.follower": "out", "gears.g2.ratio": 2.0})
    plant = DrivelinePlant(params)
    plant.set_inputs((1500.0, 0.0, 0.0, 0.0, torque["engine"], 0.0, 0.0, torque["out"]))
    plant.advance(3000)  # 0.3 s: c1 closes the 100 rad/s slip within about 0.02 s
    sample = plant.sample()
    c1, c2 = sample.clutches
    assert c1.locked and c1.slip_rad_s == 0.0
    assert not c2.locked and not c2.engaged and c2.clutch_torque_nm == 0.0
    speed = {name: shaft.speed_rad_s for name, shaft in zip(plant.shaft_names, sample.shafts,
                                                             strict=True)}
    engine_rad_s = speed["engine"]
    assert [speed[name] for name in inertia] == pytest.approx(
        [factor[name] * engine_rad_s for name in inertia], rel=1e-12)

    def generalised_nm(names) -> float:
        return sum(factor[n] * (torque[n] - damping[n] * speed[n]) for n in names)

    def reflected_kg_m2(names) -> float:
        return sum(factor[n] ** 2 * inertia[n] for n in names)

    alpha = generalised_nm(inertia) / reflected_kg_m2(inertia)
    rest = ("a", "b", "out")
    assert c1.clutch_torque_nm == pytest.approx(
        reflected_kg_m2(rest) * alpha - generalised_nm(rest), rel=1e-9)


@pytest.mark.parametrize("ratio", [2.0, 1.9])  # 1.9: (1 / 1.9) x 1.9 is not 1.0 as floats
def test_a_weak_clutch_in_parallel_with_a_locked_one_helps_it_without_chatter(ratio):
    """engine -c1-> a and engine -c2-> b, a and b geared `ratio`:1 to out, c3 slipping
    between out and a heavy x (the load). c1 (static limit 18 N m) locks; c2 (5 N m) cannot
    hold its share and slips at zero slip inside the rigid group, its kinetic torque K2 on
    the side that helps: c1 carries tau - K2, tau being what a, b and out need to turn with
    the engine (tau = J_R alpha - Q_R, as above). No rounding error's sign may turn c2
    against c1 (a 1e-15 slip did, and c1 then locked and broke every step)."""
    inertia = {"engine": 0.2, "a": 0.02, "b": 0.03, "out": 1.2, "x": 50.0}
    params = validate({
        "driveline.shafts": list(inertia), "driveline.clutches": ["c1", "c2", "c3"],
        "driveline.gears": ["g1", "g2"],
        **{f"shafts.{name}.inertia": value for name, value in inertia.items()},
        "shafts.engine.initial_speed": 25.0, "shafts.a.initial_speed": 20.0,
        "shafts.b.initial_speed": 20.0, "shafts.out.initial_speed": 20.0 / ratio,
        "shafts.x.initial_speed": -100.0,
        "clutches.c1.base": "engine", "clutches.c1.follower": "a",
        "clutches.c2.base": "engine", "clutches.c2.follower": "b",
        "clutches.c3.base": "out", "clutches.c3.follower": "x",
        "gears.g1.base": "a", "gears.g1.follower": "out", "gears.g1.ratio": ratio,
        "gears.g2.base": "b", "gears.g2.follower": "out", "gears.g2.ratio": ratio})
    plant = DrivelinePlant(params)
    k2_nm, k3_nm = 5.0 * KK / KS, 100.0
    plant.set_inputs((force_for_static_limit(18.0), 0.0, force_for_static_limit(5.0), 0.0,
                      k3_nm / (KK * R_EFF_M), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    start = plant.sample()
    locked = []
    for _ in range(6000):
        plant.advance(1)
        locked.append(plant.sample().clutches[0].locked)
    first = locked.index(True)
    assert all(locked[first:]), "c1 let go after it locked"
    sample = plant.sample()
    c1, c2, c3 = sample.clutches
    assert c2.slip_rad_s == 0.0 and not c2.locked
    assert c2.clutch_torque_nm == pytest.approx(k2_nm, rel=1e-12)
    # The rigid group engine, a, b, out (factors 1, 1, 1, 1 / ratio) and c3's kinetic
    # torque on out against x's faster reverse turn: -K3 on out.
    reflected_rest = inertia["a"] + inertia["b"] + inertia["out"] / ratio ** 2
    alpha = (-k3_nm / ratio) / (inertia["engine"] + reflected_rest)
    tau_nm = reflected_rest * alpha - (-k3_nm / ratio)
    assert c1.clutch_torque_nm == pytest.approx(tau_nm - k2_nm, rel=1e-9)
    assert abs(c1.clutch_torque_nm) <= 18.0
    lost_j = kinetic_energy_j(plant, start) - kinetic_energy_j(plant, sample)
    assert total_heat_j(sample) == pytest.approx(lost_j, rel=1e-9)


def test_results_do_not_depend_on_the_order_elements_are_listed_in():
    forward = dct(**{"clutches.c1.initial.locked": False})
    backward = {**forward, "driveline.shafts": ["output", "even", "odd", "engine"],
                "driveline.clutches": ["c2", "c1"], "driveline.gears": ["g2", "g1"]}
    plants = [DrivelinePlant(validate(forward)), DrivelinePlant(validate(backward))]
    # Inputs in each plant's own order: c1 presses first, then c2 takes over under load.
    for inputs in (((1500.0, 0, 0, 0, 0, 0, 0, -20.0), (0, 0, 1500.0, 0, -20.0, 0, 0, 0)),
                   ((300.0, 0, 2500.0, 0, 0, 0, 0, -20.0), (2500.0, 0, 300.0, 0, -20.0, 0, 0,
                                                            0))):
        for plant, plant_inputs in zip(plants, inputs, strict=True):
            plant.set_inputs(tuple(float(v) for v in plant_inputs))
            plant.advance(3000)
        named = [dict(s.named_values(p.shaft_names, p.clutch_names))
                 for p, s in ((p, p.sample()) for p in plants)]
        assert named[0] == named[1]  # bit for bit, every output by name
    assert any(named[0][f"{c}.locked"] for c in ("c1", "c2"))


def test_the_general_solver_matches_the_single_clutch_arithmetic_on_two_shafts():
    params = validate({
        "driveline.shafts": ["b", "f"], "driveline.clutches": ["c"],
        "shafts.b.inertia": 0.1, "shafts.f.inertia": 0.2, "shafts.b.initial_speed": 200.0,
        "shafts.b.damping": 0.01, "shafts.f.torque": -5.0, "clutches.c.base": "b",
        "clutches.c.follower": "f", "friction.viscous_drag_coefficient": 0.02})
    fast, general = TwoShaftDriveline(params), DrivelinePlant(params)
    assert isinstance(make_plant(params), TwoShaftDriveline)
    for force_n in (1500.0, 0.0, 1500.0):
        for plant in (fast, general):
            plant.set_inputs((force_n, 0.0, 0.0, -5.0))
        for _ in range(100):
            fast.advance(10)
            general.advance(10)
            a, b = fast.sample(), general.sample()
            assert a.clutches[0].locked == b.clutches[0].locked
            for x, y in zip(a.named_values(["b", "f"], ["c"]),
                            b.named_values(["b", "f"], ["c"]), strict=True):
                assert x[1] == pytest.approx(y[1], rel=1e-9, abs=1e-9), x[0]


# The shipped scenarios, each with the parameters it is written for.
SHIPPED = [("engagement.yaml", {}), ("lock_and_breakaway.yaml", {}),
           ("shift_force.yaml", {"geometry.shift_linkage_control": "conserving_port"}),
           ("fault_cannot_unlock.yaml", {"faults.enabled": True,
                                         "faults.behavior": "cannot_unlock",
                                         "faults.trigger": "external"})]
RENAMED = {"normal_force": "c/normal_force", "shift_force": "c/shift_force",
           "drive_torque": "base/torque", "load_torque": "follower/torque"}


def as_driveline(values: dict, scenario: Scenario) -> tuple[dict, Scenario]:
    """A single-clutch set and scenario in the driveline form: inertias, damping, torques
    and initial speeds into shafts.*, load_torque into the negative follower torque."""
    single = {**values, **scenario.initial_overrides}
    driveline = {k: v for k, v in single.items()
                 if not k.startswith(("plant.", "initial.base", "initial.follower"))}
    driveline.update({"driveline.shafts": ["base", "follower"], "driveline.clutches": ["c"],
                      "clutches.c.base": "base", "clutches.c.follower": "follower"})
    for end in ("base", "follower"):
        driveline[f"shafts.{end}.inertia"] = single.get(f"plant.{end}_inertia",
                                                        0.1 if end == "base" else 0.2)
        driveline[f"shafts.{end}.damping"] = single.get(f"plant.{end}_damping", 0.0)
        driveline[f"shafts.{end}.initial_speed"] = single.get(f"initial.{end}_speed", 0.0)
    driveline["shafts.base.torque"] = single.get("plant.drive_torque", 0.0)
    driveline["shafts.follower.torque"] = -single.get("plant.load_torque", 0.0)
    profiles = {}
    for name, profile in scenario.profiles.items():
        sign_ = -1.0 if name == "load_torque" else 1.0
        profiles[RENAMED[name]] = Profile([(t, sign_ * v) for t, v in
                                           zip(profile.times_s, profile.values, strict=True)])
    return driveline, Scenario(scenario.duration_s, {}, profiles, scenario.events)


@pytest.mark.parametrize(("scenario_file", "changes"), SHIPPED)
def test_a_two_shaft_driveline_equals_the_single_clutch_plant(scenario_file, changes):
    scenario = load_scenario(CONFIG / "scenarios" / scenario_file)
    values = {**load_params(CONFIG / "cone_clutch.yaml").to_dict(), **changes}
    values = {k: v for k, v in values.items() if not k.startswith("joints.")}
    single_samples, driveline_samples = [], []
    run_scenario(validate(values), scenario, lambda tick: single_samples.append(tick.sample))
    driveline_values, driveline_scenario = as_driveline(values, scenario)
    run_scenario(validate(driveline_values), driveline_scenario,
                 lambda tick: driveline_samples.append(tick.sample))
    assert len(single_samples) == len(driveline_samples) > 100
    for one, other in zip(single_samples, driveline_samples, strict=True):
        base, follower = other.shafts
        (clutch,) = other.clutches
        assert (one.time_s, one.base_angle_rad, one.follower_angle_rad, one.base_speed_rad_s,
                one.follower_speed_rad_s) == (other.time_s, base.angle_rad,
                                              follower.angle_rad, base.speed_rad_s,
                                              follower.speed_rad_s)
        assert tuple(one)[5:] == tuple(clutch)  # slip ... shift position, equal as floats
    assert any(s.locked for s in single_samples)
    assert all(math.isfinite(s.clutch_torque_nm) for s in single_samples)


def test_a_live_top_level_change_reaches_the_clutches_that_do_not_override_it():
    """c1 sets its own kinetic coefficient (0.28), c2 takes the top level's: a live change
    of the top level changes c2's slipping torque only, from the next tick on."""
    from clutch_sim.run.session import Event, Session

    session = Session(validate(dct(**{"clutches.c1.initial.locked": False,
                                       "shafts.engine.initial_speed": 150.0})))
    session.receive("c1/normal_force", 1000.0)
    session.receive("c2/normal_force", 1000.0)
    before = session.tick().sample.clutches
    session.request(Event("parameters", {"friction.kinetic_coefficient": 0.2}))
    after = session.tick().sample.clutches
    assert abs(after[0].clutch_torque_nm) == pytest.approx(0.28 * 1000.0 * R_EFF_M, rel=1e-12)
    assert abs(before[1].clutch_torque_nm) == pytest.approx(KK * 1000.0 * R_EFF_M, rel=1e-12)
    assert abs(after[1].clutch_torque_nm) == pytest.approx(0.2 * 1000.0 * R_EFF_M, rel=1e-12)


@pytest.mark.parametrize(("driveline", "scenario_file"), [
    ("launch", "launch"), ("dct", "dct_upshift"), ("chain", "chain_sequence")])
def test_every_shipped_driveline_runs_its_scenario_and_every_clutch_locks(driveline,
                                                                          scenario_file):
    params = load_params(CONFIG / "drivelines" / f"{driveline}.yaml")
    scenario = load_scenario(CONFIG / "drivelines" / "scenarios" / f"{scenario_file}.yaml")
    samples = []
    run_scenario(params, scenario, lambda tick: samples.append(tick.sample))
    assert len(samples) == round(scenario.duration_s * 1000) + 1
    for k, clutch in enumerate(params.driveline.clutches):
        assert any(s.clutches[k].locked for s in samples), clutch.name
    index = {shaft.name: i for i, shaft in enumerate(params.driveline.shafts)}
    for gear in params.driveline.gears:
        for s in samples[::50]:
            base = s.shafts[index[gear.base]].speed_rad_s
            follower = s.shafts[index[gear.follower]].speed_rad_s
            assert base == pytest.approx(gear.ratio * follower, rel=1e-12, abs=1e-12)


def test_a_lock_within_a_step_never_moves_a_shaft_further_than_its_speed_allows():
    """A light middle shaft: c2 locks early in the step, after which c1's slip is already
    past zero on the other side. No crossing outside the step may be taken for a lock
    (it once extrapolated to a 'fraction' of -1e4 steps)."""
    plant = DrivelinePlant(validate(chain(**{
        "shafts.a.inertia": 1.0, "shafts.b.inertia": 0.001, "shafts.c.inertia": 1.0,
        "shafts.b.initial_speed": -0.3, "shafts.c.initial_speed": 0.5})))
    start = plant.sample()
    plant.set_inputs((force_for_static_limit(1.0), 0.0, force_for_static_limit(11.7), 0.0,
                      0.0, 0.0, 0.0))
    plant.advance(1)
    sample = plant.sample()
    for shaft in sample.shafts:
        assert abs(shaft.angle_rad) <= 0.5 * plant.dt_s
    lost_j = kinetic_energy_j(plant, start) - kinetic_energy_j(plant, sample)
    assert total_heat_j(sample) == pytest.approx(lost_j, rel=1e-9)


def test_a_dct_tied_up_at_rest_holds_while_its_static_friction_can():
    """At rest with c1 locked and c2 clamped on the other ratio, the driveline cannot turn:
    c2 holds it with the torque T / (1 - 2 / 3.5) that balances the engine's T, heats not
    at all, and lets go (slipping) once that exceeds its static limit."""
    values = dct(**{f"shafts.{s}.initial_speed": 0.0 for s in ("engine", "odd", "even",
                                                               "output")})
    plant = DrivelinePlant(validate(values))
    force_n = 2000.0
    plant.set_inputs((force_n, 0.0, force_n, 0.0, 20.0, 0.0, 0.0, 0.0))
    plant.advance(2000)
    sample = plant.sample()
    assert [s.speed_rad_s for s in sample.shafts] == [0.0] * 4
    c1, c2 = sample.clutches
    assert c2.clutch_torque_nm == pytest.approx(20.0 / (1.0 - 2.0 / 3.5), rel=1e-12)
    assert (c2.slip_rad_s, c2.heat_j, c1.heat_j) == (0.0, 0.0, 0.0)
    static_nm = KS * force_n * R_EFF_M
    breaking_nm = 1.01 * static_nm * (1.0 - 2.0 / 3.5)  # just beyond what c2 can hold
    plant.set_inputs((force_n, 0.0, force_n, 0.0, breaking_nm, 0.0, 0.0, 0.0))
    plant.advance(100)
    sample = plant.sample()
    assert sample.shafts[0].speed_rad_s > 0.0 and sample.clutches[1].heat_j > 0.0


def test_a_tie_up_slows_the_driveline_to_rest_and_holds_it_without_chatter():
    """Free shafts, c1 locked, c2 clamped: c2's friction brakes the group to rest, turning
    all its kinetic energy into c2's heat, and the driveline then stays at rest exactly."""
    plant = DrivelinePlant(validate(dct()))
    start = plant.sample()
    plant.set_inputs((2000.0, 0.0, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    plant.advance(30000)  # 3 s: the group stops after about 1.8 s
    sample = plant.sample()
    assert [s.speed_rad_s for s in sample.shafts] == [0.0] * 4
    assert sample.clutches[1].heat_j == pytest.approx(kinetic_energy_j(plant, start),
                                                      rel=1e-9)
    angles = [s.angle_rad for s in sample.shafts]
    plant.advance(1000)
    assert [s.angle_rad for s in plant.sample().shafts] == angles


def test_each_shafts_effort_is_the_net_clutch_and_gear_torque_on_it():
    """c1 locked, c2 open, engine torque T, no damping: one rigid group accelerating at
    a = T / J_reflected; each shaft's effort is J_i a_i minus its own input torque."""
    plant = DrivelinePlant(validate(dct()))
    torque_nm = 50.0
    plant.set_inputs((2000.0, 0.0, 0.0, 0.0, torque_nm, 0.0, 0.0, 0.0))
    shafts = plant.sample().shafts
    factors = {"engine": 1.0, "odd": 1.0, "even": 2.0 / 3.5, "output": 1.0 / 3.5}
    inertias = {"engine": 0.2, "odd": 0.02, "even": 0.02, "output": 1.5}
    acceleration = torque_nm / sum(inertias[n] * factors[n] ** 2 for n in factors)
    for name, shaft in zip(plant.shaft_names, shafts, strict=True):
        own_nm = torque_nm if name == "engine" else 0.0
        expected = inertias[name] * factors[name] * acceleration - own_nm
        assert shaft.effort_nm == pytest.approx(expected, rel=1e-12), name


def test_a_free_driveline_turns_exactly_its_lost_kinetic_energy_into_heat():
    """Five free shafts, a reversing gear, a DCT-like pair meeting at the output and a third
    clutch beyond it, clamped and released at random for 3,000 steps (locks, breakaways,
    tie-ups, crossings): the clutches' heat is the kinetic energy lost, every time."""
    plant = DrivelinePlant(validate({
        "driveline.shafts": ["e", "i1", "i2", "o", "x"],
        "driveline.clutches": ["c1", "c2", "c3"], "driveline.gears": ["g1", "g2"],
        "shafts.e.inertia": 0.2, "shafts.e.initial_speed": 150.0,
        "shafts.i1.inertia": 0.02, "shafts.i1.initial_speed": 35.0,
        "shafts.i2.inertia": 0.03, "shafts.i2.initial_speed": -20.0,
        "shafts.o.inertia": 1.5, "shafts.o.initial_speed": 10.0,
        "shafts.x.inertia": 0.4, "shafts.x.initial_speed": 40.0,
        "clutches.c1.base": "e", "clutches.c1.follower": "i1",
        "clutches.c2.base": "e", "clutches.c2.follower": "i2",
        "clutches.c3.base": "o", "clutches.c3.follower": "x",
        "gears.g1.base": "i1", "gears.g1.follower": "o", "gears.g1.ratio": 3.5,
        "gears.g2.base": "i2", "gears.g2.follower": "o", "gears.g2.ratio": -2.0}))
    start = plant.sample()
    choices = random.Random(1)
    transitions = 0
    previous = [c.locked for c in start.clutches]
    for _ in range(60):
        plant.set_inputs((choices.choice([0.0, 500.0, 3000.0]), 0.0,
                          choices.choice([0.0, 500.0, 3000.0]), 0.0,
                          choices.choice([0.0, 800.0]), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        plant.advance(50)
        sample = plant.sample()
        lost_j = kinetic_energy_j(plant, start) - kinetic_energy_j(plant, sample)
        assert total_heat_j(sample) == pytest.approx(lost_j, rel=1e-9)
        locked = [c.locked for c in sample.clutches]
        transitions += sum(a != b for a, b in zip(previous, locked, strict=True))
        previous = locked
    assert transitions >= 5
