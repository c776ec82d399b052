"""The runs of a sweep: metrics against closed forms, and every way a run fails a row with its
reason (the plant stopping, the controller raising, values breaking the schema's rules, the
wall time running out, the worker dying) while the other runs go on."""

import math
import textwrap

import pytest
import yaml

from clutch_sim.bag import BagError
from clutch_sim.sweep.pool import run_in_pool
from clutch_sim.sweep.runner import RunResult, run_one
from clutch_sim.sweep.sampling import run_count
from clutch_sim.sweep.spec import load_spec
from clutch_sim.sweep.table import ResultsTable, read_rows
from support import ROOT

PARAMS = ROOT / "config" / "cone_clutch.yaml"
NOMINAL = yaml.safe_load(PARAMS.read_text())["/**"]["ros__parameters"]
BASE_SPEED_RAD_S = 200.0
FORCE_N = 1500.0
PUBLISH_PERIOD_S = 1.0 / NOMINAL["sim"]["publish_rate"]
STEP_S = 1.0 / NOMINAL["sim"]["step_rate"]
CONSTANT_FORCE = f"""\
duration: 0.2
initial: {{base_speed: {BASE_SPEED_RAD_S}}}
inputs:
  normal_force: [[0.0, {FORCE_N}]]
"""
# A test controller: `mode` chooses how it misbehaves, at `at_s` of simulated time.
CONTROLLERS = textwrap.dedent("""\
    import os
    import time


    class Controller:
        command_names = ("normal_force",)

        def __init__(self, settings):
            self.settings = settings

        def commands(self, state):
            mode = self.settings.get("mode", "")
            if state.time_s >= self.settings.get("at_s", 0.0):
                if mode == "raise":
                    raise RuntimeError("the test controller gives up")
                if mode == "sleep":
                    time.sleep(0.01)
                if mode == "stuck":
                    time.sleep(600)
                if mode == "die":
                    os._exit(3)
            return {"normal_force": FORCE_N}


    def factory(params, settings):
        return Controller(settings)
    """).replace("FORCE_N", repr(FORCE_N))


def sweep_spec(tmp_path, vary: dict, runs: int = 1, scenario: str = CONSTANT_FORCE,
               **document):
    (tmp_path / "scenario.yaml").write_text(scenario)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({"params": str(PARAMS), "scenario": "scenario.yaml",
                                    "runs": runs, "vary": vary, **document}, sort_keys=False))
    return load_spec(path)


@pytest.fixture
def controllers(tmp_path, monkeypatch):
    """The test controllers' module importable here and in the pool's forked workers."""
    (tmp_path / "sweep_test_controllers.py").write_text(CONTROLLERS)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "sweep_test_controllers:factory"


def mean_radius_m(outer_diameter_m: float, inner_diameter_m: float, half_angle_deg: float):
    """A cone's friction radius under uniform pressure, the wedge's 1/sin(alpha) included."""
    do, di = outer_diameter_m, inner_diameter_m
    return (do**3 - di**3) / (3.0 * (do**2 - di**2) * math.sin(math.radians(half_angle_deg)))


def expected_engagement(kinetic_coefficient: float, follower_inertia: float) -> dict:
    """A constant force on a free pair of shafts: the kinetic torque decelerates the slip
    until lock; momentum is conserved and the relative kinetic energy is the heat."""
    base_inertia = NOMINAL["plant"]["base_inertia"]
    geometry = NOMINAL["geometry"]
    torque_nm = kinetic_coefficient * FORCE_N * mean_radius_m(
        geometry["outer_diameter"], geometry["inner_diameter"], geometry["half_angle"])
    slip_rate = torque_nm * (1.0 / base_inertia + 1.0 / follower_inertia)
    reduced_inertia = base_inertia * follower_inertia / (base_inertia + follower_inertia)
    return {"lock_time_s": BASE_SPEED_RAD_S / slip_rate, "torque_nm": torque_nm,
            "heat_j": 0.5 * reduced_inertia * BASE_SPEED_RAD_S**2,
            "final_speed": base_inertia * BASE_SPEED_RAD_S / (base_inertia + follower_inertia)}


@pytest.mark.parametrize("closed", [False, True])
def test_metrics_of_an_engagement_under_a_constant_force(tmp_path, controllers, closed):
    """Open loop, and closed with a controller sending the same constant force from the
    first state on (held over the first period, as the scenario's is)."""
    vary = {"friction.kinetic_coefficient": {"grid": [0.25, 0.3]},
            "plant.follower_inertia": {"grid": [0.1, 0.3]}}
    if closed:
        spec = sweep_spec(tmp_path, vary, controller=controllers,
                          scenario="duration: 0.2\ninitial: {base_speed: 200.0}\n")
    else:
        spec = sweep_spec(tmp_path, vary)
    results = [run_one(spec, index) for index in range(run_count(spec))]
    assert [r.values for r in results] == [
        {"friction.kinetic_coefficient": mu, "plant.follower_inertia": inertia}
        for mu in (0.25, 0.3) for inertia in (0.1, 0.3)]
    for result in results:
        expected = expected_engagement(*result.values.values())
        metrics = result.metrics
        assert result.failure == ""
        # Locked at the first publish instant after the slip reaches zero.
        assert expected["lock_time_s"] - STEP_S <= metrics["lock_time"] \
            <= expected["lock_time_s"] + PUBLISH_PERIOD_S + STEP_S
        assert metrics["lock_time"] / PUBLISH_PERIOD_S == \
            pytest.approx(round(metrics["lock_time"] / PUBLISH_PERIOD_S), abs=1e-9)
        assert metrics["heat"] == pytest.approx(expected["heat_j"], rel=1e-6)
        assert metrics["base.final_speed"] == pytest.approx(expected["final_speed"], rel=1e-9)
        assert metrics["follower.final_speed"] == pytest.approx(expected["final_speed"],
                                                                rel=1e-9)
        assert metrics["max_slip"] == BASE_SPEED_RAD_S
        # Free shafts once locked: the torque falls from the kinetic one to none in a period.
        assert metrics["peak_torque_rate"] == pytest.approx(
            expected["torque_nm"] / PUBLISH_PERIOD_S, rel=1e-6)
        assert metrics["stopped"] is False
        assert metrics["peak_temperature"] > NOMINAL["thermal"]["initial_temperature"]


def test_a_clutch_that_never_locks_has_an_empty_lock_time(tmp_path):
    spec = sweep_spec(tmp_path, {"friction.kinetic_coefficient": {"grid": [0.3]}},
                      scenario=CONSTANT_FORCE.replace("0.2", "0.01"), metrics=["lock_time"])
    assert run_one(spec, 0).metrics == {"lock_time": None}


def test_a_plant_stop_is_a_failed_row_with_the_metrics_up_to_it(tmp_path):
    """1333 J into 50 J/K heats the clutch by 27 K: a 310 K limit stops it, 5000 K not."""
    spec = sweep_spec(tmp_path, {"limits.max_temperature": {"grid": [310.0, 5000.0]},
                                 "plant.follower_inertia": {"grid": [0.2]}})
    stopped, finished = run_one(spec, 0), run_one(spec, 1)
    assert stopped.failure.startswith("plant stopped at t = 0.0")
    assert "temperature" in stopped.failure
    assert stopped.metrics["stopped"] is True
    assert stopped.metrics["peak_temperature"] > NOMINAL["thermal"]["initial_temperature"]
    assert stopped.metrics["lock_time"] is None
    assert finished.failure == "" and finished.metrics["stopped"] is False


def test_values_breaking_the_schema_rules_fail_their_runs_only(tmp_path):
    """Each value is within its range (the spec passes), but an inner diameter at or above
    the outer one breaks the geometry's rule."""
    spec = sweep_spec(tmp_path, {"geometry.inner_diameter": {"grid": [0.1, 0.16]}})
    fine, broken = run_one(spec, 0), run_one(spec, 1)
    assert fine.failure == ""
    assert "geometry.inner_diameter" in broken.failure
    assert broken.metrics == {}
    assert broken.values == {"geometry.inner_diameter": 0.16}


def test_a_controller_raising_fails_its_run_with_its_message(tmp_path, controllers):
    spec = sweep_spec(tmp_path, {"controller.at_s": {"grid": [0.05]}},
                      scenario="duration: 0.1\ninitial: {base_speed: 200.0}\n",
                      controller=controllers, controller_params={"mode": "raise", "at_s": 0.0})
    result = run_one(spec, 0)
    assert result.failure.startswith(f"controller {controllers} raised at "
                                     "t = 0.05 s: RuntimeError: the test controller gives up")
    assert "\n" not in result.failure


def test_a_run_beyond_its_timeout_fails_between_ticks(tmp_path, controllers):
    """10 ms of wall time per tick, 200 ticks: far beyond a 0.2 s timeout."""
    spec = sweep_spec(tmp_path, {}, scenario="duration: 0.2\ninitial: {base_speed: 200.0}\n",
                      controller=controllers, controller_params={"mode": "sleep"},
                      timeout=0.2)
    assert run_one(spec, 0).failure == "timed out after 0.2 s of wall time"


def test_in_the_pool_a_dying_or_stuck_worker_fails_only_its_run(tmp_path, controllers):
    """Run 1 calls os._exit; run 2 sleeps inside a tick (the pool kills its worker after the
    timeout and a grace); the others finish, on the new workers the pool starts."""
    spec = sweep_spec(tmp_path, {"controller.mode": {"grid": ["", "die", "stuck", ""]}},
                      scenario="duration: 0.05\ninitial: {base_speed: 200.0}\n",
                      controller=controllers, controller_params={"mode": "", "at_s": 0.02},
                      timeout=0.5)
    results = {}
    run_in_pool(spec, range(run_count(spec)), 2,
                lambda result: results.setdefault(result.index, result))
    assert sorted(results) == [0, 1, 2, 3]
    assert [results[index].failure for index in range(4)] == [
        "", "worker died running it", "timed out after 0.5 s of wall time", ""]
    assert results[0].metrics == results[3].metrics == run_one(spec, 0).metrics
    assert results[0].metrics["stopped"] is False


def test_a_table_resumed_after_a_kill_stays_readable_if_killed_again(tmp_path):
    """Rows appended after a line cut short must not continue it: a second kill before the
    sorted rewrite would leave a table --resume could not read."""
    path = tmp_path / "results.csv"
    header = ["index", "x", "failure"]
    path.write_text("index,x,failure\n2,0.5,\n0,0.25,\n1,0.")
    table = ResultsTable.resume(path, header)
    assert sorted(table.rows) == [0, 2]
    table.add(RunResult(1, {"x": 0.125}))
    table.add(RunResult(3, {"x": 1.0}, failure="plant stopped: hot"))
    # Killed here, before finish(): what is on disk reads back whole.
    assert read_rows(path, header) == {0: ["0", "0.25", ""], 1: ["1", "0.125", ""],
                                       2: ["2", "0.5", ""],
                                       3: ["3", "1.0", "plant stopped: hot"]}
    table.finish()
    assert path.read_text() == ("index,x,failure\n0,0.25,\n1,0.125,\n2,0.5,\n"
                                "3,1.0,plant stopped: hot\n")


def test_a_bag_that_cannot_be_written_is_the_callers_error_not_the_runs(tmp_path):
    # The run itself is fine: its row must not say otherwise, and the caller (sweep-rerun,
    # keep: all) reports the bag.
    spec = sweep_spec(tmp_path, {"plant.follower_inertia": {"grid": [0.2]}})

    def refusing_recorder(bag_path, run_params, scenario, closed):
        raise BagError(f"bag directory {bag_path} already exists")

    with pytest.raises(BagError, match="already exists"):
        run_one(spec, 0, tmp_path / "bag", start_recorder=refusing_recorder)
