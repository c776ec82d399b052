"""The README's first command end to end: node, stand-in controller, recording, review."""

import json
import os
import signal
import subprocess
import time

import pytest

from clutch_sim.bag.stream import BagStream
from support import (
    CONFIG,
    ROOT,
    NodeProcess,
    child_env,
    cli_command,
    run_cli,
    unique_domain_id,
)

pytestmark = pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark


def test_demo_engages_locks_heats_up_and_leaves_bag_and_plot(tmp_path):
    bag = tmp_path / "demo"
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    result = run_cli("demo", "--output", str(bag), timeout_s=120.0, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "engagement 1" in result.stdout and "locked after" in result.stdout
    assert "engaging it with clutch-sim-controller" in result.stdout  # closed loop
    plot = tmp_path / "demo.png"
    assert plot.read_bytes()[:4] == b"\x89PNG"
    review = json.loads(run_cli("review", str(bag), "--json", env=env).stdout)
    [engagement] = review["engagements"]
    assert engagement["lock_s"] is not None
    # The controller's 0.3 s profile, stretched by whatever the loaded VM stalls it.
    assert 0.1 < engagement["time_to_lock_s"] < 3.0
    # Realtime: the controller's timing varies, the physics does not.
    assert review["final_base_speed_rad_s"] == review["final_follower_speed_rad_s"]
    assert abs(review["final_base_speed_rad_s"] - 200.0 / 3.0) < 1e-9
    assert abs(engagement["slip_energy_j"] - 0.5 * (0.1 * 0.2 / 0.3) * 200.0**2) < 1e-6
    assert review["peak_temperature_k"] > 320.0 and review["source"] == "node"
    assert run_cli("resimulate", str(bag), env=env).returncode == 0  # realtime bags are exact


def test_drive_without_a_node_is_a_clear_error(tmp_path):
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.1\ninputs: {normal_force: [[0.0, 10.0]]}\n")
    result = run_cli("drive", "--scenario", str(scenario), "--wait", "1", env=env)
    assert result.returncode == 2 and "no clutch_sim node answered" in result.stderr
    assert "Traceback" not in result.stderr


def test_demo_refuses_a_scenario_beyond_the_limits_before_starting_the_node(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.1\ninputs: {normal_force: [[0.0, 2.0e6]]}\n")
    result = run_cli("demo", "--scenario", str(scenario), "--output", str(tmp_path / "bag"),
                     timeout_s=60.0)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "inputs.normal_force at t = 0 s: 2e+06 is beyond limits.max_force" in result.stderr
    assert "starting the clutch_sim node" not in result.stdout
    assert not (tmp_path / "bag").exists()


def test_demo_of_the_dct_shifts_from_the_first_clutch_to_the_second(tmp_path):
    bag = tmp_path / "dct"
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    result = run_cli("demo", "--driveline", "dct", "--output", str(bag), timeout_s=180.0,
                     cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "clutch c1 (engine -> odd)" in result.stdout
    assert (tmp_path / "dct.png").read_bytes()[:4] == b"\x89PNG"
    review = json.loads(run_cli("review", str(bag), "--json", env=env).stdout)
    c1, c2 = review["clutches"]["c1"], review["clutches"]["c2"]
    # Launch on c1, which opens for the upshift; c2 closes and holds to the end.
    assert c1["lock_times_s"] and c1["unlock_times_s"]
    assert c2["lock_times_s"] and not c2["unlock_times_s"]
    assert c1["lock_times_s"][0] < c2["lock_times_s"][0]
    speeds = review["final_speeds_rad_s"]
    assert abs(speeds["engine"] - speeds["even"]) < 1e-9  # c2 locked
    assert abs(speeds["even"] - 2.0 * speeds["output"]) < 1e-9 * speeds["even"]
    assert run_cli("resimulate", str(bag), env=env).returncode == 0


def run_driveline_demo(tmp_path, driveline: str) -> tuple[str, dict]:
    """`clutch-sim demo --driveline DRIVELINE`: its output, and its bag's review, once the bag
    re-simulates bit for bit."""
    bag = tmp_path / driveline
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    result = run_cli("demo", "--driveline", driveline, "--output", str(bag), timeout_s=180.0,
                     cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert (tmp_path / f"{driveline}.png").read_bytes()[:4] == b"\x89PNG"
    assert run_cli("resimulate", str(bag), env=env).returncode == 0
    return result.stdout, json.loads(run_cli("review", str(bag), "--json", env=env).stdout)


def assert_upshift_to_direct_drive(review: dict, low: str) -> None:
    """The low gear's element holds, then lets go before c_high locks for good; the gear set
    ends in direct drive, the wheel at the carrier's speed over the final drive's 6."""
    low_gear, high_gear = review["clutches"][low], review["clutches"]["c_high"]
    assert low_gear["lock_times_s"] and low_gear["unlock_times_s"]
    assert high_gear["lock_times_s"] and not high_gear["unlock_times_s"]
    assert low_gear["unlock_times_s"][-1] < high_gear["lock_times_s"][0]
    speeds = review["final_speeds_rad_s"]
    assert speeds["sun"] > 0.0
    for member in ("ring", "carrier"):
        assert abs(speeds[member] - speeds["sun"]) <= 1e-9 * speeds["sun"]
    assert abs(speeds["carrier"] - 6.0 * speeds["wheel"]) <= 1e-9 * speeds["carrier"]


def test_demo_of_the_two_speed_hands_the_brake_over_to_the_clutch(tmp_path):
    stdout, review = run_driveline_demo(tmp_path, "planetary_two_speed")
    assert "clutch b_low (ground -> ring)" in stdout
    assert_upshift_to_direct_drive(review, "b_low")


def test_demo_of_the_freewheel_upshift_lets_the_freewheel_go_by_itself(tmp_path):
    stdout, review = run_driveline_demo(tmp_path, "freewheel_upshift")
    assert "clutch f_low (ground -> ring)" in stdout
    assert_upshift_to_direct_drive(review, "f_low")


def test_demo_of_the_launch_shuffle_locks_on_a_wound_up_halfshaft(tmp_path):
    stdout, review = run_driveline_demo(tmp_path, "launch_shuffle")
    assert "spring halfshaft (axle -> wheel)" in stdout
    clutch = review["clutches"]["c"]
    assert clutch["lock_times_s"] and not clutch["unlock_times_s"]
    speeds = review["final_speeds_rad_s"]
    assert speeds["engine"] == speeds["input"] > 0.0
    assert abs(speeds["input"] - 12.0 * speeds["axle"]) <= 1e-9 * speeds["input"]
    halfshaft = review["springs"]["halfshaft"]
    # Driving forward, the wheel lags the axle: the twist (wheel - axle) goes negative.
    assert halfshaft["min_twist_rad"] < 0.0 and halfshaft["peak_torque_nm"] > 0.0


def test_drive_refuses_an_input_no_plant_has(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.1\ninputs: {c1/normal_forces: [[0.0, 10.0]]}\n")
    result = run_cli("drive", "--scenario", str(scenario), "--wait", "1")
    assert result.returncode == 2 and "inputs.c1/normal_forces" in result.stderr
    assert "<clutch>/normal_force" in result.stderr and "Traceback" not in result.stderr


def test_demo_with_the_scenario_player_writes_under_clutch_sim_demo(tmp_path):
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    result = run_cli("demo", "--player", "scenario", timeout_s=120.0, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    [bag] = [path for path in (tmp_path / "clutch_sim_demo").iterdir() if path.is_dir()]
    assert f"recording to clutch_sim_demo/{bag.name})" in result.stdout
    assert bag.with_name(bag.name + ".png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["clutch_sim_demo"]
    assert "clutch-sim drive: played" in result.stdout
    assert "initial state is the node's to set" not in result.stdout  # the demo set it


def test_drive_names_the_initial_state_the_node_does_not_have(tmp_path):
    domain_id = unique_domain_id()
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.1\ninitial: {base_speed: 200.0, follower_speed: 0.0}\n"
                        "inputs: {normal_force: [[0.0, 10.0]]}\n")
    node = NodeProcess(domain_id, ["-r", "__ns:=/clutch"])  # its defaults: both at rest
    try:
        result = run_cli("drive", "--scenario", str(scenario),
                         env={"ROS_DOMAIN_ID": str(domain_id)})
    finally:
        node.stop(signal.SIGINT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == ("clutch-sim drive: the scenario's initial state "
                                             "is the node's to set: -p initial.base_speed:=200.0")


def test_ctrl_c_stops_the_demo_and_keeps_its_bag(tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text("duration: 60.0\ninitial: {base_speed: 200.0}\n"
                        "inputs: {normal_force: [[0.0, 0.0], [0.1, 0.0], [0.3, 1500.0]]}\n")
    bag = tmp_path / "bag"
    demo = subprocess.Popen(cli_command("demo", "--scenario", str(scenario), "--output",
                                        str(bag)),
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=child_env(unique_domain_id()),
                            start_new_session=True)  # a group of its own, as in a terminal
    try:
        deadline = time.monotonic() + 60.0
        while not list(bag.glob("*.mcap")):  # the node records
            assert time.monotonic() < deadline and demo.poll() is None, "no recording"
            time.sleep(0.05)
        os.killpg(demo.pid, signal.SIGINT)  # Ctrl-C: every process of the terminal's group
        _, stderr = demo.communicate(timeout=60)
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGKILL)
            demo.wait()
    assert demo.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == (f"clutch-sim demo: interrupted (Ctrl-C); the bag "
                                               f"{bag} holds the run up to there")
    assert BagStream(bag).message_counts["/clutch/joint_states"] > 0  # closed: it has a summary


def test_demo_runs_a_scenario_with_the_parameters_file_it_names(tmp_path):
    # shift_force.yaml names config/conserving_port.yaml: without it the demo would refuse
    # its shift_force input as inert (physical_signal mode).
    bag = tmp_path / "shift"
    env = {"ROS_DOMAIN_ID": str(unique_domain_id())}
    result = run_cli("demo", "--scenario", str(CONFIG / "scenarios" / "shift_force.yaml"),
                     "--output", str(bag), timeout_s=120.0, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    review = json.loads(run_cli("review", str(bag), "--json").stdout)
    assert review["lock_times_s"] and review["heat_j"] > 0.0
