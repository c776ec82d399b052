"""A controller in the loop without ROS (clutch_sim.run.controller_loop, run_scenario's
`controller`): the triggered lockstep's timeline against closed forms, what a controller is
given, and every way a controller can be wrong, each refused or reported naming it."""

import math
import sys
import textwrap

import pytest

from clutch_sim.config.params_file import load_params
from clutch_sim.run.controller_loop import (
    ControllerError,
    ControllerInLoop,
    load_controller,
    make_controller,
)
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import ScenarioError, parse_scenario
from clutch_sim.sim_time import to_ns

PERIOD_S = 1e-3  # the default publish period
BASE_INERTIA = 0.1  # kg m^2, the defaults' J_B and J_F
FOLLOWER_INERTIA = 0.2


class Scripted:
    """Sends `law(state)` on `name`, keeping every state it was given."""

    def __init__(self, name: str, law):
        self.command_names = (name,)
        self.law, self.states = law, []

    def commands(self, state):
        self.states.append(state)
        return {self.command_names[0]: self.law(state)}


def _run(controller, scenario: dict, overrides: dict | None = None, reference: str = "test:x"):
    params = load_params(None, overrides or {})
    parsed = parse_scenario(scenario)
    ticks = []
    run_scenario(params, parsed, ticks.append,
                 controller=ControllerInLoop(controller, reference, params, parsed))
    return ticks


def test_the_command_from_the_state_at_t_n_holds_over_the_period_after_it():
    # The clutch open, no damping: the base shaft integrates the drive torque exactly, so its
    # speed at t_N is the sum of the commands held over each period before it. A command
    # applied one period late (or early) would shift every term by one.
    def torque_nm(state):
        return 1.0 + state.stamp_ns // 1_000_000  # 1 N m more each period: n + 1 at t_n

    controller = Scripted("drive_torque", torque_nm)
    ticks = _run(controller, {"duration": 0.05})
    assert len(ticks) == 51 and len(controller.states) == 50  # the last state is not answered
    for n, tick in enumerate(ticks):
        expected_rad_s = sum(1.0 + k for k in range(n)) * PERIOD_S / BASE_INERTIA
        assert tick.sample.base_speed_rad_s == pytest.approx(expected_rad_s, rel=1e-12, abs=1e-15)
    # Each state is the one of its tick, before the command answering it.
    assert [state.stamp_ns for state in controller.states] == [n * 1_000_000 for n in range(50)]
    assert controller.states[0].base_speed_rad_s == 0.0


def test_a_controller_is_given_the_published_values_typed_as_the_test_kit_decodes_them():
    controller = Scripted("normal_force", lambda state: 100.0)
    _run(controller, {"duration": 0.01, "initial": {"base_speed": 50.0}},
         {"thermal.initial_temperature": 320.0})
    first, later = controller.states[0], controller.states[-1]
    assert type(first.stamp_ns) is int and first.time_s == 0.0
    assert later.stamp_ns == to_ns(later.time_s) == 9_000_000
    # Through the Celsius a Temperature message carries, as the fixture decodes it.
    assert first.temperature_k == (320.0 - 273.15) + 273.15
    assert first.shafts["base_shaft"].speed_rad_s == 50.0 and first.slip_rad_s == -50.0
    assert later.applied_normal_force_n > 0.0  # the force it sent acts, after the threshold
    assert type(later.locked) is bool


def test_scenario_inputs_and_the_controller_act_together_on_the_same_timeline():
    # The controller drives the base, the scenario loads the follower from 0.05 s on: each
    # value at t_n holds over [t_n, t_n+1), whoever gives it.
    controller = Scripted("drive_torque", lambda state: 4.0)
    ticks = _run(controller, {"duration": 0.1, "inputs": {
        "load_torque": {"step": {"height": 2.0, "start_time": 0.05}}}})
    final = ticks[-1].sample
    assert final.base_speed_rad_s == pytest.approx(4.0 * 0.1 / BASE_INERTIA, rel=1e-12)
    assert final.follower_speed_rad_s == pytest.approx(-2.0 * 0.05 / FOLLOWER_INERTIA,
                                                       rel=1e-12)


def test_a_non_finite_or_excessive_command_is_rejected_as_the_node_rejects_it():
    def law(state):
        n = state.stamp_ns // 1_000_000
        return 2.0 if n < 5 else (math.nan if n % 2 else math.inf)

    ticks = _run(Scripted("drive_torque", law), {"duration": 0.02})
    rejected = [name for tick in ticks for name, _, _ in tick.rejected]
    assert rejected == ["drive_torque"] * 15
    # The last good command holds: the speed keeps rising at 2 N m / J_B, every value finite.
    assert ticks[-1].sample.base_speed_rad_s == pytest.approx(2.0 * 0.02 / BASE_INERTIA,
                                                              rel=1e-12)
    assert all(math.isfinite(value) for tick in ticks for value in tick.sample
               if isinstance(value, float))


def test_a_scenario_input_the_controller_commands_is_refused_by_name():
    with pytest.raises(ScenarioError, match=r"inputs: normal_force: the controller "
                                            r"test:x commands it"):
        _run(Scripted("normal_force", lambda state: 0.0),
             {"duration": 0.01, "inputs": {"normal_force": [[0.0, 10.0]]}})


@pytest.mark.parametrize(("controller", "message"), [
    (Scripted("c1/normal_force", lambda state: 0.0),
     r"commands 'c1/normal_force', which this plant does not take \(it takes normal_force, "),
    (Scripted("normal_force", lambda state: 1 / 0),
     r"raised at t = 0 s: ZeroDivisionError: division by zero \(.*test_controller_loop.py:\d+\)"),
    (Scripted("normal_force", lambda state: "10"),
     r"sent normal_force = '10' at t = 0 s: not a number"),
    (Scripted("normal_force", lambda state: True), r"sent normal_force = True at t = 0 s"),
])
def test_a_wrong_controller_is_reported_naming_it_and_what_it_did(controller, message):
    with pytest.raises(ControllerError, match=r"controller test:x " + message):
        _run(controller, {"duration": 0.01})


def test_a_command_outside_command_names_is_refused_at_the_tick_it_is_sent():
    class Stray(Scripted):
        def commands(self, state):
            return {"shift_force": 1.0} if state.time_s > 0.002 else {}

    with pytest.raises(ControllerError, match=r"sent 'shift_force' at t = 0.003 s, not one "
                                              r"of its command_names \(normal_force\)"):
        _run(Stray("normal_force", None), {"duration": 0.01})


def test_an_actuator_model_takes_its_command_not_the_normal_force():
    with pytest.raises(ControllerError, match="does not take .*pressure_command"):
        _run(Scripted("normal_force", lambda state: 0.0), {"duration": 0.01},
             {"actuator.model": "hydraulic"})


@pytest.fixture
def controller_module(tmp_path, monkeypatch):
    """A module of factories on sys.path, as a user's controller would be."""
    (tmp_path / "user_controllers.py").write_text(textwrap.dedent("""
        class Hold:
            command_names = ("normal_force",)

            def __init__(self, force_n):
                self.force_n = force_n

            def commands(self, state):
                return {"normal_force": self.force_n}


        def hold(params, controller_params):
            # It is given the nominal parameters and its own settings.
            assert params["plant.base_inertia"] == 0.1
            return Hold(controller_params["force_n"])


        def broken(params, controller_params):
            raise RuntimeError("no calibration")


        def not_a_controller(params, controller_params):
            return 42
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "user_controllers"
    sys.modules.pop("user_controllers", None)


def test_a_factory_is_loaded_by_module_and_name_and_given_its_settings(controller_module):
    params = load_params(None)
    controller = make_controller(f"{controller_module}:hold", params, {"force_n": 250.0})
    ticks = _run(controller, {"duration": 0.005})
    assert ticks[-1].sample.normal_force_n == 250.0


@pytest.mark.parametrize(("reference", "message"), [
    ("user_controllers", r"must be MODULE:FACTORY"),
    (":hold", r"must be MODULE:FACTORY"),
    ("no_such_module_here:hold", r"cannot import no_such_module_here .*PYTHONPATH"),
    ("user_controllers:missing", r"user_controllers has no callable missing"),
    ("user_controllers:broken", r"the factory raised RuntimeError: no calibration"),
    ("user_controllers:not_a_controller", r"the factory returned int, not a controller"),
])
def test_a_bad_reference_or_factory_is_refused_naming_it(controller_module, reference,
                                                          message):
    with pytest.raises(ControllerError, match=message):
        make_controller(reference, load_params(None), {})


def test_load_controller_returns_the_factory_itself(controller_module):
    import user_controllers

    assert load_controller(f"{controller_module}:hold") is user_controllers.hold
