"""A sweep's spec, checked whole before any run (every refusal names its culprit), and the
values of run i: grid cell i // runs, sample i % runs, from the seed and i alone."""

import random

import pytest
import yaml

from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.run.controller_loop import ControllerError
from clutch_sim.sweep.sampling import run_count, run_values
from clutch_sim.sweep.spec import Grid, Normal, load_spec
from support import CONFIG, ROOT

PARAMS = ROOT / "config" / "cone_clutch.yaml"
EXAMPLE_CONTROLLER = "clutch_sim.control.closed_loop:engagement_controller"
OPEN_LOOP = """\
duration: 0.1
initial: {base_speed: 200.0}
inputs:
  normal_force: [[0.0, 1500.0]]
"""


def write_spec(tmp_path, scenario: str = OPEN_LOOP, **document) -> str:
    (tmp_path / "scenario.yaml").write_text(scenario)
    spec = {"params": str(PARAMS), "scenario": "scenario.yaml", **document}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return str(path)


@pytest.mark.parametrize(("vary", "culprit"), [
    ({"friction.no_such_coefficient": {"uniform": [0.2, 0.3]}}, "friction.no_such_coefficient"),
    ({"friction.kinetic_coefficient": {"uniform": [0.2, 2.5]}}, "must be at most 2"),
    ({"friction.kinetic_coefficient": {"normal": {"mean": 0.3, "std": 0.1, "min": -0.1,
                                                  "max": 0.5}}}, "friction.kinetic_coefficient"),
    ({"thermal.initial_temperature": {"choice": [300.0, -1.0]}}, "thermal.initial_temperature"),
    ({"friction.kinetic_coefficient": {"poisson": [0.3]}}, "'poisson'"),
    ({"friction.kinetic_coefficient": {"uniform": [0.3, 0.2]}}, "a < b"),
    ({"friction.kinetic_coefficient": {"normal": {"mean": 0.3, "std": 0.1}}}, "mean, std"),
    # [0.29, 0.31] holds 2 * 0.01 / (sqrt(2 pi) 2) = 0.4 % of a normal of std 2.
    ({"friction.kinetic_coefficient": {"normal": {"mean": 0.3, "std": 2.0, "min": 0.29,
                                                  "max": 0.31}}}, "keeps 0.40% of its draws"),
    ({"friction.model": {"uniform": [0.2, 0.3]}}, "friction.model"),
    ({"friction.kinetic_coefficient": {"grid": []}}, "non-empty"),
    ({"initial.base_speed": {"grid": [100.0]}}, "initial.base_speed"),
    ({"controller.kp": {"uniform": [0.6, 1.0]}}, "only with a controller"),
])
def test_an_invalid_vary_entry_is_refused_by_name(tmp_path, vary, culprit):
    with pytest.raises(ConfigFileError) as refused:
        load_spec(write_spec(tmp_path, vary=vary))
    message = str(refused.value)
    assert f"vary: {next(iter(vary))}" in message
    assert culprit in message
    assert "\n" not in message


@pytest.mark.parametrize(("document", "culprit"), [
    ({"metrics": ["lock_time", "efficiency"]}, "'efficiency'"),
    ({"metrics": ["heat", "heat"]}, "twice"),
    ({"keep": "some"}, "keep: 'some'"),
    ({"runs": 0}, "runs: 0"),
    ({"seed": -1}, "seed: -1"),
    ({"timeout": 0}, "timeout: 0"),
    ({"repeat": 3}, "unknown key 'repeat'"),
    ({"controller_params": {"kp": 1.0}}, "controller_params: given without a controller"),
    ({"controller": EXAMPLE_CONTROLLER, "controller_params": {"kp": 1.0},
      "vary": {"controller.ki": {"uniform": [0.1, 0.2]}}}, "controller.ki: 'ki'"),
])
def test_a_bad_spec_key_is_refused_by_name(tmp_path, document, culprit):
    with pytest.raises(ConfigFileError, match="sweep spec") as refused:
        load_spec(write_spec(tmp_path, **document))
    assert culprit in str(refused.value)


def test_a_controller_is_checked_against_the_scenario_before_any_run(tmp_path):
    """The scenario gives normal_force, which the example controller commands."""
    with pytest.raises(ValueError, match="normal_force: the controller"):
        load_spec(write_spec(tmp_path, controller=EXAMPLE_CONTROLLER))
    with pytest.raises(ControllerError, match="no_such_module"):
        load_spec(write_spec(tmp_path, controller="no_such_module:factory"))


def test_the_spec_resolves_relative_to_its_file_and_keeps_the_vary_order(tmp_path):
    vary = {"thermal.initial_temperature": {"choice": [253.15, 300.0]},
            "friction.kinetic_coefficient": {"uniform": [0.25, 0.35]},
            "plant.follower_inertia": {"normal": {"mean": 0.2, "std": 0.02, "min": 0.1,
                                                  "max": 0.3}},
            "actuator.initial_wear": {"grid": [0.0, 0.00025]}}
    spec = load_spec(write_spec(tmp_path, vary=vary, runs=3, seed=7))
    assert spec.scenario_path == (tmp_path / "scenario.yaml").resolve()
    assert list(spec.vary) == list(vary)
    assert spec.vary["plant.follower_inertia"] == Normal(0.2, 0.02, 0.1, 0.3)
    assert isinstance(spec.vary["actuator.initial_wear"], Grid)
    # The resolved spec reads back as the same spec.
    resolved = tmp_path / "resolved.yaml"
    resolved.write_text(yaml.safe_dump(spec.to_yaml(), sort_keys=False))
    assert load_spec(resolved) == spec


def spec_with(tmp_path, vary: dict, runs: int, seed: int = 7):
    return load_spec(write_spec(tmp_path, vary=vary, runs=runs, seed=seed))


def test_run_i_is_grid_cell_i_over_runs_and_grids_multiply(tmp_path):
    spec = spec_with(tmp_path, {"actuator.initial_wear": {"grid": [0.0, 0.00025, 0.0005]},
                                "friction.kinetic_coefficient": {"uniform": [0.25, 0.35]},
                                "thermal.initial_temperature": {"grid": [253.15, 300.0]}},
                     runs=4)
    assert run_count(spec) == 3 * 2 * 4
    cells = [(wear, temperature) for wear in (0.0, 0.00025, 0.0005)
             for temperature in (253.15, 300.0)]  # the last grid changes fastest
    for index in range(run_count(spec)):
        values = run_values(spec, index)
        assert (values["actuator.initial_wear"],
                values["thermal.initial_temperature"]) == cells[index // 4]
        assert 0.25 <= values["friction.kinetic_coefficient"] <= 0.35
    with pytest.raises(IndexError):
        run_values(spec, run_count(spec))


def test_values_depend_on_the_seed_and_the_index_alone(tmp_path):
    vary = {"friction.kinetic_coefficient": {"uniform": [0.25, 0.35]},
            "thermal.initial_temperature": {"choice": [253.15, 300.0, 353.15]}}
    spec = spec_with(tmp_path, vary, runs=40)
    in_order = [run_values(spec, index) for index in range(run_count(spec))]
    subset = random.Random(5).sample(range(run_count(spec)), 15)
    assert {index: run_values(spec, index) for index in subset} == \
        {index: in_order[index] for index in subset}
    assert len({values["friction.kinetic_coefficient"] for values in in_order}) == 40
    assert {values["thermal.initial_temperature"] for values in in_order} == \
        {253.15, 300.0, 353.15}
    other_seed = spec_with(tmp_path, vary, runs=40, seed=8)
    assert run_values(other_seed, 3) != in_order[3]


def test_a_truncated_normal_stays_within_min_and_max(tmp_path):
    """A std as wide as the interval: untruncated, a third of the draws would fall outside."""
    spec = spec_with(tmp_path, {"plant.follower_inertia": {
        "normal": {"mean": 0.2, "std": 0.1, "min": 0.15, "max": 0.3}}}, runs=300)
    draws = [run_values(spec, index)["plant.follower_inertia"] for index in range(300)]
    assert 0.15 <= min(draws) and max(draws) <= 0.3
    # Truncated below the mean closer than above: the mean of the draws is above it.
    assert sum(draws) / len(draws) > 0.2
    assert min(draws) < 0.16 and max(draws) > 0.29



def test_bags_of_a_run_with_impairments_may_be_kept(tmp_path):
    # Its bag holds the states as published and their truth (docs/impairments.md, In bags).
    (tmp_path / "scenario.yaml").write_text("duration: 0.1\n")
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "params": str(CONFIG / "impairments" / "realistic_sensors.yaml"),
        "scenario": "scenario.yaml", "keep": "failed"}))
    loaded = load_spec(spec)
    assert loaded.keep == "failed" and loaded.nominal.impairments


def test_a_resolved_spec_refuses_a_file_changed_since_the_sweep_began(tmp_path):
    spec = load_spec(write_spec(tmp_path, vary={"friction.kinetic_coefficient": {
        "uniform": [0.25, 0.35]}}))
    assert set(spec.inputs) == {"params", "scenario", "controller"}
    assert spec.inputs["controller"] is None and len(spec.inputs["scenario"]) == 64
    resolved = tmp_path / "resolved.yaml"
    resolved.write_text(yaml.safe_dump(spec.to_yaml(), sort_keys=False))
    assert load_spec(resolved) == spec  # unchanged: the same spec
    (tmp_path / "scenario.yaml").write_text(OPEN_LOOP.replace("1500.0", "900.0"))
    with pytest.raises(ConfigFileError, match=r"inputs: the scenario file changed since the "
                                              r"sweep began"):
        load_spec(resolved)
