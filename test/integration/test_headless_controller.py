"""The example engagement controller in the loop without ROS (clutch_sim.run.controller_loop)
against the same controller as its own node through the clutch_plant fixture in triggered
lockstep: the same states, float for float (with impairments: as received, with their
truth), and the same commands; and `clutch-sim simulate --controller` from the command
line."""

import subprocess
import sys

import pytest

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.config.params_file import load_params
from clutch_sim.control.closed_loop import engagement_controller
from clutch_sim.run.controller_loop import ControllerInLoop
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.plant_state import PlantStateBuilder
from clutch_sim.run.scenario import parse_scenario
from clutch_sim.sim_time import to_ns
from support import ROOT

PERIODS = 600  # 0.6 s at 1 kHz: the engagement and its hold
FACTORY = "clutch_sim.control.closed_loop:engagement_controller"
REALISTIC_SENSORS = ROOT / "config/impairments/realistic_sensors.yaml"
# By actuator, and with the shipped impairments: the plant's parameters file and overrides
# and the controller's settings, as in the node tests (test_engagement_controller.py,
# test_kiss_point_adaptation.py).
CASES = {
    "ideal": (None, {"initial.base_speed": 200.0}, {"feedforward_lead_s": 0.0005}),
    "hydraulic": (None, {"initial.base_speed": 200.0, "actuator.model": "hydraulic"},
                  {"actuator": "hydraulic", "feedforward_lead_s": 0.0005,
                   "command_latency_s": 0.0}),
    "realistic_sensors": (REALISTIC_SENSORS, {"initial.base_speed": 200.0},
                          {"feedforward_lead_s": 0.0005}),
}


def _published(samples) -> list:
    """The samples as a bag holds them: stamps in whole nanoseconds, no heat (a bag's reader
    sums it from the power), the rest float for float."""
    return [sample._replace(time_s=to_ns(sample.time_s), heat_j=None) for sample in samples]


def _node_arguments(settings: dict) -> list[str]:
    arguments = ["--ros-args", "-r", "__ns:=/clutch"]
    for name, value in settings.items():
        arguments += ["-p", f"{name}:={value}"]
    return [sys.executable, "-m", "msg_adapters.engagement_controller", *arguments]


class _Given:
    """A controller that keeps every state it is given."""

    def __init__(self, controller):
        self.controller, self.command_names, self.states = (
            controller, controller.command_names, [])

    def commands(self, state):
        self.states.append(state)
        return self.controller.commands(state)


def _headless(params_file, overrides: dict, settings: dict):
    """(the PlantState of every tick, the PlantStates the controller is given: as received,
    the recorded-run samples, the commands by tick time) of the controller headless."""
    params = load_params(params_file, overrides)
    scenario = parse_scenario({"duration": PERIODS / 1000.0})
    given = _Given(engagement_controller(params, settings))
    controller = ControllerInLoop(given, FACTORY, params, scenario)
    builder, states, samples, commands = PlantStateBuilder(params), [], [], []

    def observe(tick) -> None:
        states.append(builder.state(tick))
        samples.append(tick.sample)
        commands.extend((to_ns(tick.time_s), name, value) for name, value in tick.commands)

    run_scenario(params, scenario, observe, controller=controller)
    return states, given.states, samples, commands


@pytest.mark.parametrize("case", CASES)
def test_headless_and_triggered_node_give_the_same_states_float_for_float(clutch_plant, case):
    params_file, overrides, settings = CASES[case]
    states, given, samples, commands = _headless(params_file, overrides, settings)
    assert len(states) == PERIODS + 1 and states[-1].stamp_ns == PERIODS * 1_000_000
    assert len(given) == PERIODS  # every state but the last is answered
    assert any(state.clutch.locked for state in states)  # it engaged: the check means much
    impaired = params_file is not None
    # Impaired, what the controller is given differs from the exact state, and carries
    # each impaired field's exact value (the shipped file's speeds and torque).
    assert all((state != exact) == impaired
               for state, exact in zip(given, states[:-1], strict=True))
    assert all(len(state.truth) == (3 if impaired else 0) for state in given)

    plant = clutch_plant(params_file, overrides=overrides, mode="triggered",
                         controller=_node_arguments(settings), timeout_s=60.0)
    received = []

    def keep(state) -> bool:
        received.append(state)
        return state.time_s >= PERIODS * 1e-3

    plant.wait_for(keep, timeout_s=120.0)
    plant.stop()
    # Every state the fixture received, as it decoded it, is the one the headless controller
    # is given at its stamp (all but the last, which none answers).
    by_stamp = {state.stamp_ns: state for state in given}
    matched = [state for state in received if state.stamp_ns in by_stamp]
    assert len(matched) >= PERIODS // 2  # a loaded machine may drop a few, not most
    for state in matched:
        assert state == by_stamp[state.stamp_ns], state.time_s
    # The plant's bag has every period: its outputs and the commands it applied, each at
    # the tick that applied it, are the headless run's.
    run = load_run(plant.bag)
    assert _published(run.samples()[:PERIODS + 1]) == _published(samples)
    recorded = [(tick.time_ns, name, value) for tick in run.ticks
                for name, value in tick.commands if tick.time_ns <= PERIODS * 1_000_000]
    assert recorded == commands


def _simulate(tmp_path, *arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "msg_adapters.cli", "simulate", "--quiet",
                           *arguments], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)


def test_simulate_with_a_controller_runs_it_in_the_loop_and_records_a_triggered_bag(tmp_path):
    scenario = tmp_path / "coast.yaml"
    scenario.write_text("duration: 0.6\ninitial: {base_speed: 200.0}\n")
    result = _simulate(tmp_path, "--scenario", str(scenario), "--controller", FACTORY,
                       "--controller-param", "feedforward_lead_s=0.0005",
                       "--record", str(tmp_path / "bag"))
    assert result.returncode == 0, result.stderr
    _, _, headless_samples, _ = _headless(*CASES["ideal"])
    run = load_run(tmp_path / "bag")
    assert run.info["mode"] == "triggered"  # re-simulation applies commands before advancing
    assert _published(run.samples()) == _published(headless_samples)
    resimulated = subprocess.run(
        [sys.executable, "-m", "msg_adapters.cli", "resimulate", str(tmp_path / "bag")],
        capture_output=True, text=True, timeout=120)
    assert resimulated.returncode == 0 and "bit-identical" in resimulated.stdout, \
        resimulated.stdout + resimulated.stderr


@pytest.mark.parametrize(("arguments", "message"), [
    (["--controller", "no_such_module:make"],
     "controller no_such_module:make: cannot import no_such_module"),
    (["--controller", "clutch_sim.control.closed_loop"], "must be MODULE:FACTORY"),
    (["--controller", "clutch_sim.control.closed_loop:no_factory"],
     "clutch_sim.control.closed_loop has no callable no_factory"),
    (["--controller", FACTORY, "--controller-param", "kp=0.8"],
     "unknown controller parameter 'kp'"),
    (["--controller-param", "kp=0.8"], "--controller-param: given without --controller"),
])
def test_a_bad_controller_is_one_line_naming_it(tmp_path, arguments, message):
    scenario = tmp_path / "coast.yaml"
    scenario.write_text("duration: 0.1\n")
    result = _simulate(tmp_path, "--scenario", str(scenario), *arguments)
    assert result.returncode == 2
    assert result.stderr.startswith("clutch-sim simulate: error: ") and message in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.splitlines()) == 1


def test_a_scenario_input_the_controller_commands_is_refused_by_name(tmp_path):
    result = _simulate(tmp_path, "--scenario", str(ROOT / "config/scenarios/engagement.yaml"),
                       "--controller", FACTORY, "--csv", str(tmp_path / "out.csv"))
    assert result.returncode == 2
    assert ("inputs: normal_force: the controller clutch_sim.control.closed_loop:"
            "engagement_controller commands it") in result.stderr
    assert not list(tmp_path.iterdir())  # refused before any file
