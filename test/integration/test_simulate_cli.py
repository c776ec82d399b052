"""`clutch-sim simulate` end to end, and malformed scenarios."""

import csv

import pytest

from support import CONFIG

HEADER = ("time,base_speed,follower_speed,slip,clutch_torque,normal_force,temperature,power,"
          "heat,locked,engaged,faulted,shift_position")


def test_engagement_scenario_writes_one_row_per_publish_period(cli, tmp_path):
    out = tmp_path / "run.csv"
    result = cli("simulate", "--params", str(CONFIG / "cone_clutch.yaml"), "--scenario",
                 str(CONFIG / "scenarios/engagement.yaml"), "--csv", str(out))
    assert result.returncode == 0, result.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == HEADER
    rows = list(csv.DictReader(lines))
    assert len(rows) == 1001  # 1 s at 1 kHz including t = 0
    assert float(rows[0]["time"]) == 0.0 and float(rows[-1]["time"]) == pytest.approx(1.0)
    assert float(rows[0]["base_speed"]) == 200.0
    final = rows[-1]
    assert final["locked"] == "1" and final["engaged"] == "1" and final["faulted"] == "0"
    assert float(final["base_speed"]) == pytest.approx(200.0 * 0.1 / 0.3, rel=1e-12)
    heat = float(final["heat"])
    assert heat == pytest.approx(0.5 * (0.1 * 0.2 / 0.3) * 200.0**2, rel=1e-9)
    assert float(final["temperature"]) == pytest.approx(300.0 + heat / 50.0)
    assert "lock at" in result.stdout and "heat" in result.stdout
    assert not (tmp_path / "run.csv.partial").exists()


def test_events_trigger_and_reset_a_fault(cli, tmp_path):
    out = tmp_path / "fault.csv"  # with the file the scenario names: config/faults_enabled.yaml
    result = cli("simulate", "--scenario", str(CONFIG / "scenarios/fault_cannot_unlock.yaml"),
                 "--csv", str(out))
    assert result.returncode == 0, result.stderr
    rows = {round(float(r["time"]), 3): r for r in csv.DictReader(out.open())}
    assert rows[0.499]["faulted"] == "0" and rows[0.5]["faulted"] == "1"
    assert rows[1.4]["locked"] == "1"  # force released at 1.01 s, but it cannot unlock
    assert rows[1.5]["faulted"] == "0" and rows[1.502]["locked"] == "0"


@pytest.mark.parametrize(("text", "message"), [
    ("inputs: {}\n", "'duration' (simulated seconds) is required"),
    ("duration: -1\n", "duration must be greater than 0"),
    ("duration: 1\ninputs: {torque: [[0, 1]]}\n", "inputs.torque: not one of"),
    ("duration: 1\ninputs: {normal_force: [[0, 1], [0, 2]]}\n", "strictly increasing"),
    ("duration: 1\ninputs: {normal_force: [[0, .nan]]}\n", "expected a finite number"),
    ("duration: 1\ninputs: {normal_force: [5]}\n", "expected [time, value]"),
    ("duration: 1\nevents: [{time: 1, action: explode}]\n", "'explode' is not one of"),
    ("duration: 1\ninitial: {speed: 1}\n", "initial.speed is not one of"),
    ("duration: 1\nwhatever: 1\n", "unknown key 'whatever'"),
    ("duration: 1\nparams: nope.yaml\n", "params: no file "),
])
def test_malformed_scenario_is_refused_with_a_clear_message(cli, tmp_path, text, message):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(text)
    result = cli("simulate", "--scenario", str(scenario), "--csv", str(tmp_path / "x.csv"))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert message in result.stderr and "bad.yaml" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()


def test_bad_parameter_and_missing_file_are_one_line_errors(cli, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    geometry: {inner_diameter: 0.2}\n")
    scenario = str(CONFIG / "scenarios/engagement.yaml")
    result = cli("simulate", "--params", str(params), "--scenario", scenario)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "parameter 'geometry.inner_diameter' = 0.2: must be less than" in result.stderr
    result = cli("simulate", "--scenario", str(tmp_path / "nope.yaml"))
    assert result.returncode == 2 and "nope.yaml" in result.stderr
    assert "Traceback" not in result.stderr


def test_table_range_error_stops_the_run_and_keeps_the_partial_file(cli, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    friction: {model: velocity, extrapolation: "
                      "error, relative_velocity_vector: [0.0, 50.0, 100.0]}\n")
    out = tmp_path / "run.csv"
    result = cli("simulate", "--params", str(params), "--scenario",
                 str(CONFIG / "scenarios/engagement.yaml"), "--csv", str(out))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "friction.kinetic_coefficient_vector" in result.stderr
    assert "relative velocity 200.0" in result.stderr
    assert not out.exists() and (tmp_path / "run.csv.partial").exists()

