"""Scenarios that say what they need, through `clutch-sim simulate` and `clutch-sim drive` as
real processes: the parameters file a scenario names, the inputs and events its parameters
make inert, the bound on its duration, and simulate's progress bar on a terminal."""

import csv
import re
import signal

import pytest
import yaml

from support import CONFIG, NodeProcess, TerminalRun, run_cli, unique_domain_id

# Every shipped scenario, the driveline and actuator ones with the files they name.
SHIPPED = sorted(CONFIG.glob("**/scenarios/*.yaml"))
ENGAGEMENT = CONFIG / "scenarios" / "engagement.yaml"
SHIFT_FORCE = CONFIG / "scenarios" / "shift_force.yaml"
FAULT = CONFIG / "scenarios" / "fault_cannot_unlock.yaml"


@pytest.mark.parametrize("scenario", SHIPPED, ids=lambda path: path.name)
def test_every_shipped_scenario_runs_with_no_params_and_shows_its_lock_and_fault(cli,
                                                                                 scenario):
    result = cli("simulate", "--scenario", str(scenario))
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no note, and no bar: stderr is not a terminal
    assert re.search(r"^ *lock at +\d", result.stdout, re.MULTILINE), result.stdout
    events = yaml.safe_load(scenario.read_text()).get("events", [])
    for event in (e for e in events if e["action"] == "trigger_fault"):
        assert f"fault at            {event['time']:.4f} s" in result.stdout


def test_given_params_win_over_the_scenarios_with_a_note(cli, tmp_path):
    params = tmp_path / "heavy.yaml"
    params.write_text("/**:\n  ros__parameters:\n    geometry: {shift_linkage_control: "
                      "conserving_port}\n    thermal: {mass: 100.0}\n")
    result = cli("simulate", "--params", str(params), "--scenario", str(SHIFT_FORCE))
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [
        f"clutch-sim simulate: using --params {params}, not "
        f"{SHIFT_FORCE.parent / '..' / 'conserving_port.yaml'} that scenario "
        f"'{SHIFT_FORCE}' names"]
    # 1333.3 J of friction work into 100 J/K instead of the named file's 50 J/K.
    assert "final 313.33 K" in result.stdout


@pytest.mark.parametrize(("scenario", "message"), [
    (SHIFT_FORCE, "inputs.shift_force has no effect: geometry.shift_linkage_control is "
                  "'physical_signal' (set it to 'conserving_port', e.g. with "
                  "config/conserving_port.yaml)"),
    (FAULT, "events[0] (trigger_fault at 0.5 s) has no effect: faults.enabled is false (set it "
            "to true, e.g. with config/faults_enabled.yaml)"),
])
def test_an_input_or_event_the_given_params_make_inert_is_refused_by_name(cli, tmp_path,
                                                                          scenario, message):
    out = tmp_path / "run.csv"
    result = cli("simulate", "--params", str(CONFIG / "cone_clutch.yaml"), "--scenario",
                 str(scenario), "--csv", str(out))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    note, error = result.stderr.splitlines()
    assert note.startswith("clutch-sim simulate: using --params ")
    assert error == f"clutch-sim simulate: error: scenario '{scenario}': {message}"
    assert not out.exists()


def test_a_duration_beyond_the_bound_is_refused_before_the_run(cli, tmp_path):
    scenario = tmp_path / "forever.yaml"
    scenario.write_text("duration: 1.0e+12\ninputs: {normal_force: [[0.0, 100.0]]}\n")
    out = tmp_path / "run.csv"
    result = cli("simulate", "--scenario", str(scenario), "--csv", str(out))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [
        f"clutch-sim simulate: error: scenario '{scenario}': duration 1e+12 s is 1e+15 publish "
        "periods at 1000 Hz, more than the 1e+07 a run may have (at most 10000 s at this rate)"]
    assert not out.exists()


def test_simulate_draws_a_progress_bar_on_a_terminal_and_none_with_quiet():
    run = TerminalRun("simulate", "--scenario", str(ENGAGEMENT))
    code, stdout = run.finish()
    assert code == 0 and "lock at" in stdout
    assert "simulate engagement.yaml:" in run.shown and "/1.0 s [" in run.shown
    quiet = TerminalRun("simulate", "--scenario", str(ENGAGEMENT), "--quiet")
    code, stdout = quiet.finish()
    assert code == 0 and "lock at" in stdout
    assert quiet.shown == ""


def test_ctrl_c_under_the_bar_keeps_the_rows_and_closes_the_bag(tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text("duration: 3600.0\ninitial: {base_speed: 200.0}\n"
                        "inputs: {normal_force: [[0.0, 10.0]]}\n")
    out, bag = tmp_path / "run.csv", tmp_path / "bag"
    run = TerminalRun("simulate", "--scenario", str(scenario), "--csv", str(out),
                      "--record", str(bag))
    run.read_until(r"\| *(?!0\.0/)\d+\.\d/3600\.0 s")  # the bar has moved: rows written
    run.process.send_signal(signal.SIGINT)
    code, stdout = run.finish()
    assert code == 130 and "Traceback" not in run.shown
    # One line on stderr (the terminal) says what was kept.
    (said,) = [line for line in run.shown.splitlines() if "interrupted" in line]
    assert said.strip().startswith("clutch-sim simulate: interrupted (Ctrl-C); run stopped at t =")
    assert f"rows so far kept in {out}.partial; the bag {bag} holds the run up to there" in said
    rows = list(csv.DictReader((tmp_path / "run.csv.partial").open()))
    assert len(rows) >= 500 and not out.exists()
    review = run_cli("review", str(bag))
    assert review.returncode == 0, review.stderr
    # The run stops between two ticks: the bag ends where the rows do.
    bag_duration_s = float(re.search(r"^duration +([\d.]+) s", review.stdout, re.M)[1])
    assert bag_duration_s == pytest.approx(float(rows[-1]["time"]), abs=1e-6)


@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
def test_drive_says_which_event_a_node_without_faults_refused():
    """The player does not read the node's parameters: the node's answer tells."""
    domain_id = unique_domain_id()
    node = NodeProcess(domain_id, ["-r", "__ns:=/clutch"])
    try:
        result = run_cli("drive", "--scenario", str(FAULT), timeout_s=60.0,
                         env={"ROS_DOMAIN_ID": str(domain_id)})
    finally:
        node.stop(signal.SIGINT)
    assert result.returncode == 0, result.stderr
    assert "played" in result.stdout
    assert result.stderr.splitlines() == [
        "clutch-sim drive: the node refused trigger_fault at 0.5 s: faults.enabled is false: "
        "no fault is modelled"]
