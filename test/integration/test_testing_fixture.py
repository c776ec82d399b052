"""The controller teams' test kit (msg_adapters.testing and its pytest plugin) through real
node processes: what a test reads, the bags it keeps, the domain ids it leases and that no
process it starts outlives it."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from clutch_sim.model.geometry import effective_radius_m
from msg_adapters.testing import (
    PlantError,
    PlantStopped,
    ProcessExited,
    ServiceRefused,
    lease_domain_id,
)
from support import CONFIG, ROOT, run_cli

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
KINETIC_NM = 0.3 * 1500.0 * RADIUS_M  # kK FN r_eff at 1500 N
BASE_KG_M2, FOLLOWER_KG_M2 = 0.1, 0.2  # config/cone_clutch.yaml
COMMON_SPEED_RAD_S = 200.0 * BASE_KG_M2 / (BASE_KG_M2 + FOLLOWER_KG_M2)
# |slip| falls at kK FN r (1/JB + 1/JF) from 200 rad/s.
SLIP_TIME_S = 200.0 / (KINETIC_NM * (1 / BASE_KG_M2 + 1 / FOLLOWER_KG_M2))
PERIOD_S = 0.001
DCT = CONFIG / "drivelines" / "dct.yaml"
# A controller process: one normal_force of 1500 N per joint_states, like a team's would be,
# publishing only once its publisher has matched the node's subscription (docs/test_kit.md).
CONTROLLER = """
import time
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

rclpy.init()
node = rclpy.create_node("team_controller", namespace="/clutch")
reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
force = node.create_publisher(Float64, "normal_force", reliable)
while not force.get_subscription_count():
    time.sleep(0.01)
node.create_subscription(
    JointState, "joint_states", lambda state: force.publish(Float64(data=1500.0)),
    QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
               durability=DurabilityPolicy.TRANSIENT_LOCAL))
executor = EventsExecutor()
executor.add_node(node)
while True:
    executor.spin_once(timeout_sec=0.1)
"""


def test_a_lockstep_engagement_locks_at_the_momentum_conserving_speed(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 200.0})
    plant.publish("normal_force", 1500.0)
    state = plant.step()
    assert state.time_s == PERIOD_S and state.engaged and not state.locked
    assert state.clutch_torque_nm == pytest.approx(KINETIC_NM)
    assert (state.base.effort_nm, state.follower.effort_nm) == (-state.clutch_torque_nm,
                                                                state.clutch_torque_nm)
    state = plant.step_until(lambda s: s.locked, max_periods=200)
    # The force applies from the first period's end on.
    assert state.time_s == pytest.approx(PERIOD_S + SLIP_TIME_S, abs=PERIOD_S)
    assert state.base_speed_rad_s == state.follower_speed_rad_s == pytest.approx(
        COMMON_SPEED_RAD_S, rel=1e-12)
    assert state.slip_rad_s == 0.0 and state.power_w == 0.0
    # The kinetic energy lost heats the 50 J/K thermal mass from 300 K: in kelvin.
    lost_j = 0.5 * (BASE_KG_M2 * FOLLOWER_KG_M2 / (BASE_KG_M2 + FOLLOWER_KG_M2)) * 200.0**2
    assert state.temperature_k == pytest.approx(300.0 + lost_j / 50.0, rel=1e-9)


def test_many_periods_in_one_call_give_the_bits_of_single_steps(clutch_plant):
    """Through the lock (a step split at zero slip) and on: one ~/step of 150 periods, 150
    of one, and 150 published every period end in the same floats; the last two's
    histories are the same rows."""
    plants = [clutch_plant(overrides={"initial.base_speed": 200.0}) for _ in range(3)]
    for plant in plants:
        plant.publish("normal_force", 1500.0)
    whole, single, every = plants
    whole.step(150)
    for _ in range(150):
        single.step()
    every.step(150, every_period=True)
    assert whole.state.locked and whole.state.time_s == pytest.approx(0.15)
    assert whole.state == single.state == every.state
    rows, every_rows = single.history(), every.history()
    assert len(rows) == len(every_rows) == 150 and len(whole.history()) == 1
    assert rows.missed_periods == every_rows.missed_periods == 0  # lockstep: every period
    for name in ("base_shaft", "follower_shaft"):
        assert np.array_equal(rows.shafts[name].speed_rad_s,
                              every_rows.shafts[name].speed_rad_s)
    assert np.array_equal(rows.temperature_k, every_rows.temperature_k)
    assert np.array_equal(rows.locked, every_rows.locked) and rows.locked[-1]
    assert len({plant.domain_id for plant in plants}) == 3  # three at once, apart


def test_the_history_has_one_row_per_published_period_at_its_time(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 100.0})
    for _ in range(5):
        plant.step()
    plant.publish("normal_force", 200.0)
    plant.step(25, every_period=True)  # three calls of at most 10 periods
    plant.step(40)  # one tick: one row
    history = plant.history()
    expected_s = [k * PERIOD_S for k in range(1, 31)] + [0.07]
    assert history.time_s.tolist() == pytest.approx(expected_s, abs=1e-12)
    assert len(history) == len(history.base_speed_rad_s) == len(history.locked) == 31
    assert history.applied_normal_force_n.tolist() == [0.0] * 5 + [200.0] * 26
    assert history.base_speed_rad_s[0] == 100.0 and np.all(np.diff(history.base_speed_rad_s)
                                                           [5:] < 0.0)
    assert history.locked.dtype == bool and history.temperature_k[0] == 300.0
    assert plant.state.time_s == history.time_s[-1]


def test_wait_for_times_out_naming_the_condition(clutch_plant):
    plant = clutch_plant()
    with pytest.raises(TimeoutError) as waited:
        plant.wait_for(lambda s: s.locked, timeout_s=0.3)
    message = str(waited.value)
    assert message.startswith("timed out after 0.3 s waiting for `")
    assert "lambda s: s.locked" in message and "no state received" in message
    assert "a lockstep plant advances only when stepped" in message
    plant.step(2)
    with pytest.raises(TimeoutError, match=r"the newest state is of t = 0.002 s"):
        plant.wait_for(lambda s: s.time_s > 1.0, timeout_s=0.2)
    assert plant.wait_for(lambda s: not s.locked, timeout_s=0.2).time_s == 0.002


def test_faults_trigger_and_reset_through_the_services(clutch_plant):
    plant = clutch_plant(overrides={"initial.locked": True, "faults.enabled": True,
                                    "faults.trigger": "external"})
    plant.publish("normal_force", 500.0)
    plant.publish("drive_torque", 10.0)
    assert plant.step(3).locked
    plant.trigger_fault()
    state = plant.step()
    assert state.faulted and not state.engaged
    with pytest.raises(ServiceRefused, match="trigger_fault refused"):
        plant.trigger_fault()  # already active
    plant.reset_fault()
    plant.step()
    assert not plant.step().faulted
    unfaulted = clutch_plant()
    with pytest.raises(ServiceRefused, match="faults.enabled"):
        unfaulted.trigger_fault()


def test_a_driveline_plant_names_every_shaft_and_clutch(clutch_plant):
    plant = clutch_plant(DCT, {"clutches.c1.faults.enabled": True,
                               "clutches.c1.faults.trigger": "external"})
    assert plant.command_names[:2] == ["c1/normal_force", "c1/shift_force"]
    plant.publish("c1/normal_force", 800.0)
    plant.publish("engine/torque", 50.0)
    state = plant.step(2)
    assert list(state.shafts) == ["engine", "odd", "even", "output"]
    assert list(state.clutches) == ["c1", "c2"]
    assert state.clutches["c1"].applied_normal_force_n == 800.0
    assert state.clutches["c2"].applied_normal_force_n == 0.0
    assert state.shafts["engine"].speed_rad_s != 100.0  # driven and braked by c1
    with pytest.raises(AttributeError, match="clutches c1, c2: use clutches"):
        _ = state.locked
    plant.trigger_fault("c1")
    assert plant.step().clutches["c1"].faulted
    with pytest.raises(ServiceRefused, match="c2/trigger_fault refused"):
        plant.trigger_fault("c2")
    with pytest.raises(ValueError, match="no clutch 'c3'"):
        plant.trigger_fault("c3")
    history = plant.history()
    assert history.clutches["c1"].faulted.tolist() == [False, True]
    assert set(history.shafts) == {"engine", "odd", "even", "output"}


def test_joint_commands_and_a_stopping_plant(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 200.0})
    plant.publish_joint_commands(["clutch_actuator"], [700.0])
    assert plant.step().applied_normal_force_n == 700.0
    plant.publish("drive_torque", 1.0e5)  # 1e6 rad/s^2: past limits.max_speed in 0.1 s
    with pytest.raises(PlantStopped, match="plant stopped at t = ") as stopped:
        plant.step(200)
    assert stopped.value.state.time_s == pytest.approx(0.201)
    with pytest.raises(ValueError, match="no command 'normal_forc'"):
        plant.publish("normal_forc", 1.0)


def test_a_triggered_plant_and_a_controller_process_close_the_loop(clutch_plant, tmp_path):
    script = tmp_path / "controller.py"
    script.write_text(CONTROLLER)
    plant = clutch_plant(overrides={"initial.base_speed": 200.0}, mode="triggered",
                         controller=[sys.executable, str(script)])
    state = plant.wait_for(lambda s: s.locked, timeout_s=60.0)
    # The controller answers the state at t = 0: the force applies from the start.
    assert state.time_s == pytest.approx(SLIP_TIME_S, abs=PERIOD_S)
    assert state.base_speed_rad_s == pytest.approx(COMMON_SPEED_RAD_S, rel=1e-12)
    with pytest.raises(PlantError, match="advances a lockstep plant; this one is triggered"):
        plant.step()
    history = plant.history()
    assert history.time_s[0] == 0.0 and history.applied_normal_force_n[0] == 0.0
    # Every period once, in order: nothing lost, nothing matched across periods.
    periods = np.round(history.time_s / PERIOD_S)
    assert np.array_equal(periods, np.arange(len(history)))
    assert np.all(history.applied_normal_force_n[1:] == 1500.0)


def test_a_triggered_plant_holds_other_commands_for_the_next_trigger(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 100.0}, mode="triggered")
    assert plant.wait_for(lambda s: True, timeout_s=30.0).time_s == 0.0  # published at start
    plant.publish("drive_torque", 20.0)  # no trigger: nothing advances
    with pytest.raises(TimeoutError):
        plant.wait_for(lambda s: s.time_s > 0.0, timeout_s=0.3)
    plant.publish("normal_force", 300.0)  # the trigger: both apply, then one period
    state = plant.wait_for(lambda s: s.time_s > 0.0, timeout_s=30.0)
    assert state.time_s == PERIOD_S and state.applied_normal_force_n == 300.0
    slipping_nm = 0.3 * 300.0 * RADIUS_M
    base_speed = 100.0 + (20.0 - slipping_nm) / BASE_KG_M2 * PERIOD_S
    assert state.base_speed_rad_s == pytest.approx(base_speed, rel=1e-9)
    plant.publish("normal_force", float("nan"))  # rejected: still one period, last good value
    state = plant.wait_for(lambda s: s.time_s > PERIOD_S, timeout_s=30.0)
    assert state.time_s == 2 * PERIOD_S and state.applied_normal_force_n == 300.0


@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
def test_a_realtime_plant_runs_on_its_own(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 200.0}, mode="realtime")
    plant.wait_for(lambda s: s.time_s >= 0.05, timeout_s=30.0)
    plant.publish("normal_force", 1500.0)
    state = plant.wait_for(lambda s: s.locked, timeout_s=30.0)
    assert state.base_speed_rad_s == pytest.approx(COMMON_SPEED_RAD_S, rel=1e-12)
    history = plant.history()
    steps = np.diff(np.round(history.time_s / PERIOD_S))
    assert np.all(steps >= 1)  # a late tick catches up: it may skip periods, never repeat
    pressed = history.applied_normal_force_n == 1500.0
    assert pressed[-1] and not pressed[0] and np.all(np.diff(pressed.astype(int)) >= 0)


def test_two_processes_never_lease_the_same_domain_id(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "from msg_adapters.testing import lease_domain_id; "
         "lease = lease_domain_id(); print(lease.domain_id, flush=True); input()"],
        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        held = int(holder.stdout.readline())
        leases = [lease_domain_id() for _ in range(3)]
        ids = [lease.domain_id for lease in leases]
        assert held not in ids and len(set(ids)) == 3
        assert all(1 <= i < 100 or 220 <= i <= 232 for i in [held, *ids])
        for lease in leases:
            lease.release()
    finally:
        holder.kill()
        holder.wait(timeout=10)


def test_stop_kills_a_node_and_a_controller_that_ignore_sigint(clutch_plant):
    ignores_sigint = [sys.executable, "-c", "import signal, time; "
                      "signal.signal(signal.SIGINT, signal.SIG_IGN); time.sleep(120)"]
    plant = clutch_plant(controller=ignores_sigint, stop_timeout_s=1.0)
    time.sleep(0.5)  # the controller's interpreter has set its handler
    os.kill(plant.node.pid, signal.SIGSTOP)  # a hung node: it handles no signal at all
    start_s = time.monotonic()
    assert plant.stop() == -signal.SIGKILL
    assert plant.controller_exit_code == -signal.SIGKILL
    assert time.monotonic() - start_s < 2 * 1.0 + 3.0
    assert not _alive(plant.node.pid) and not _alive(plant.controller.pid)


def test_a_killed_test_process_leaves_no_node_behind(tmp_path):
    script = tmp_path / "dies.py"
    script.write_text("import time\nfrom msg_adapters.testing import SimulatedPlant\n"
                      "plant = SimulatedPlant()\nprint(plant.node.pid, flush=True)\n"
                      "time.sleep(120)\n")
    test_process = subprocess.Popen([sys.executable, str(script)], cwd=ROOT,
                                    stdout=subprocess.PIPE, text=True)
    try:
        node_pid = int(test_process.stdout.readline())
        assert "msg_adapters.node" in Path(f"/proc/{node_pid}/cmdline").read_text()
    finally:
        test_process.kill()  # no finalizer runs: the kernel must end the node
        test_process.wait(timeout=10)
    deadline = time.monotonic() + 10.0
    while _alive(node_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    survived = _alive(node_pid)
    if survived:
        os.kill(node_pid, signal.SIGKILL)  # the node checked above: ours, not to leak
    assert not survived


def test_a_node_that_dies_fails_the_wait_with_its_stderr(clutch_plant, tmp_path):
    plant = clutch_plant()
    plant.step()
    os.kill(plant.node.pid, signal.SIGKILL)
    with pytest.raises(ProcessExited, match=r"(?s)node exited with code -9 while waiting for "
                                            r"~/step of 1 period\(s\).*running in lockstep"):
        plant.step()
    broken = [sys.executable, "-c", "import sys; sys.exit('controller: no gains configured')"]
    plant = clutch_plant(controller=broken)
    with pytest.raises(ProcessExited, match=r"(?s)controller exited with code 1 .*no gains"):
        plant.wait_for(lambda s: s.locked, timeout_s=30.0)


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie waiting for its reaper has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


INNER_TESTS = """
import pytest


def test_passes(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 50.0})
    assert plant.step(3).base_speed_rad_s == 50.0


def test_fails(clutch_plant):
    plant = clutch_plant(overrides={"initial.base_speed": 50.0})
    plant.publish("normal_force", 400.0)
    plant.step(20)
    assert plant.state.locked, "not locked yet"
"""


def run_inner_pytest(tmp_path: Path, *options: str) -> subprocess.CompletedProcess:
    """A team's test file run by pytest in a process of its own, the plugin found through
    its entry point."""
    (tmp_path / "test_team.py").write_text(textwrap.dedent(INNER_TESTS))
    env = {key: value for key, value in os.environ.items() if not key.startswith("PYTEST_")}
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                           "test_team.py", "--clutch-sim-bag-dir", str(tmp_path / "bags"),
                           *options], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120, check=False)


def test_a_failing_test_keeps_its_bag_and_names_it(tmp_path):
    done = run_inner_pytest(tmp_path)
    assert done.returncode == 1 and "1 failed, 1 passed" in done.stdout, done.stdout
    bag = tmp_path / "bags" / "test_fails"
    assert "clutch_sim bags (kept)" in done.stdout
    assert f"review: clutch-sim review {bag};" in done.stdout
    assert (bag / "metadata.yaml").is_file() and not (tmp_path / "bags" / "test_passes").exists()
    review = run_cli("review", str(bag), "--json", timeout_s=60)
    assert review.returncode == 0, review.stderr
    summary = json.loads(review.stdout)  # what the failing test's plant did
    assert summary["duration_s"] == pytest.approx(0.02) and summary["mode"] == "lockstep"
    assert summary["final_base_speed_rad_s"] < 50.0


def test_keep_bags_keeps_a_passing_tests_bag(tmp_path):
    done = run_inner_pytest(tmp_path, "--clutch-sim-keep-bags", "-k", "passes")
    assert done.returncode == 0, done.stdout
    assert (tmp_path / "bags" / "test_passes" / "metadata.yaml").is_file()
    assert "clutch_sim bags" not in done.stdout
