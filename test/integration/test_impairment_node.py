"""Impairments in the node, through its real topics: what a lockstep node publishes equals
what the headless run computes for the same inputs (clutch_sim.run.impairment_run, itself
tested against the effects' definitions in test_impairment_effects.py), float for float:
value effects, delays with their stamps, drops with ~/impairments/dropped naming them, the
Temperature variance, truth, ~/reset, a tick of several periods; the command link against
its closed form, lockstep and triggered; live settings and refusals; diagnostics."""

import json
import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterType, ParameterValue
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Float64

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.analysis.review import review
from clutch_sim.bag.reader import read_bag
from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.impairment_run import StateImpairments
from clutch_sim.run.impairment_streams import ImpairmentStream
from clutch_sim.run.scenario import parse_scenario
from clutch_sim.sim_time import time_at_step_s, to_ns
from support import run_cli

PERIOD_S = 1e-3
SPEED_QUANTUM = 2 * math.pi / 60  # 1 rpm
# Value effects on a joint_states field; hold and delay on clutch_torque; noise, a stuck
# sensor and drops on temperature; drops on joint_states (lockstep allows them).
IMPAIRMENTS = {
    "impairments.names": ["speed_sensor", "torque_estimate", "oil_temperature", "joint_link"],
    "impairments.speed_sensor.topic": "joint_states",
    "impairments.speed_sensor.field": "velocity",
    "impairments.speed_sensor.joint": "base_shaft",
    "impairments.speed_sensor.bias": 0.2,
    "impairments.speed_sensor.noise_std": 0.5,
    "impairments.speed_sensor.quantization": SPEED_QUANTUM,
    "impairments.speed_sensor.seed": 1,
    "impairments.torque_estimate.topic": "clutch_torque",
    "impairments.torque_estimate.field": "data",
    "impairments.torque_estimate.hold_periods": 3,
    "impairments.torque_estimate.delay": 0.002,
    "impairments.torque_estimate.seed": 2,
    "impairments.oil_temperature.topic": "temperature",
    "impairments.oil_temperature.field": "temperature",
    "impairments.oil_temperature.noise_std": 0.5,
    "impairments.oil_temperature.stuck_at": 0.015,
    "impairments.oil_temperature.drop_rate": 0.3,
    "impairments.oil_temperature.seed": 3,
    "impairments.joint_link.topic": "joint_states",
    "impairments.joint_link.drop_rate": 0.2,
    "impairments.joint_link.seed": 4,
    "impairments.publish_truth": True,
}
START = {"initial.base_speed": 200.0, "initial.follower_speed": 0.0}
DROPPED = "clutch_sim/impairments/dropped"
TRUTH = "clutch_sim/truth/impairments/"
EXACT = "clutch_sim/truth/states/"  # the exact messages of the delayed or dropping topics
TOPICS = {"joint_states": JointState, "clutch_torque": Float64, "temperature": Temperature,
          "applied_normal_force": Float64, DROPPED: DiagnosticArray,
          **{TRUTH + name: Float64 for name in ("speed_sensor", "torque_estimate",
                                                "oil_temperature")},
          EXACT + "joint_states": JointState, EXACT + "clutch_torque": Float64,
          EXACT + "temperature": Temperature}


def ros_args(values: dict) -> list[str]:
    arguments = []
    for name, value in values.items():
        if isinstance(value, list):
            value = "[" + ",".join(value) + "]"
        elif isinstance(value, bool):
            value = str(value).lower()
        arguments += ["-p", f"{name}:={value}"]
    return arguments


def set_double(controller, name: str, value: float):
    """The node's answer to setting a double parameter (its SetParametersResult)."""
    return controller.set_parameter(name, ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def stamp_ns(message) -> int:
    return message.header.stamp.sec * 10**9 + message.header.stamp.nanosec


class PeriodRecorder:
    """Steps a lockstep node and files what each period published under its period: every
    period publishes ~/impairments/dropped, and the topics it names are missing."""

    def __init__(self, controller):
        self.controller = controller
        self.periods: list[dict] = []  # per published period: topic -> message

    def step(self) -> dict:
        controller, received = self.controller, self.controller.received
        before = {topic: len(messages) for topic, messages in received.items()}
        response = controller.call("step")
        assert response.success, response.message
        controller.spin_until(lambda: len(received[DROPPED]) > before[DROPPED], 20.0,
                              "~/impairments/dropped")
        dropped = {status.name for status in received[DROPPED][-1].status}
        expected = [topic for topic in received if topic not in dropped]
        controller.spin_until(lambda: all(len(received[t]) > before[t] for t in expected),
                              20.0, "the period's other topics")
        period = {topic: received[topic][-1] for topic in expected}
        assert all(len(received[t]) == before[t] for t in dropped)  # missing: that topic only
        self.periods.append(period)
        return period


def headless_periods(params, scenario_document: dict) -> list[dict]:
    """The impaired signals (StateImpairments.period) and dropped topics of every period."""
    impairments, periods = StateImpairments(params), []

    def observe(tick):
        published = impairments.period(tick)
        periods.append((tick.time_s, published, set(impairments.dropped_topics),
                        dict(impairments.stamps_ns)))
    run_scenario(params, parse_scenario(scenario_document), observe)
    return periods


# The normal force ramps from the first step on (so the clutch torque moves and its hold
# shows): the node is sent period k's value before step k, applied at its tick; the headless
# run has it as a profile through every tick time (10 steps a period at 10 kHz).
def ramp(period: int) -> float:
    return 100.0 + 10.0 * (period - 1) if period else 0.0


def scenario(forces: list[float], events=()) -> dict:
    points = [[time_at_step_s(10 * k, 10_000.0), force] for k, force in enumerate(forces)]
    return {"duration": (len(forces) - 1) * PERIOD_S, "initial": {"base_speed": 200.0},
            "inputs": {"normal_force": points}, "events": list(events)}


def assert_period_equals(period: dict, expected) -> None:
    time_s, published, dropped, stamps = expected
    assert {s.name for s in period[DROPPED].status} == dropped
    assert stamp_ns(period[DROPPED]) == to_ns(time_s)  # the period's own stamp
    assert all(status.hardware_id for status in period[DROPPED].status)
    if "joint_states" not in dropped:
        joints = period["joint_states"]
        assert joints.velocity[0] == published["base_speed"].value
        assert stamp_ns(joints) == stamps["joint_states"] == to_ns(time_s)
        assert period[TRUTH + "speed_sensor"].data == published["base_speed"].exact
    assert period["clutch_torque"].data == published["clutch_torque"].value
    assert period[TRUTH + "torque_estimate"].data == published["clutch_torque"].exact
    if "temperature" not in dropped:
        assert period["temperature"].temperature == published["temperature_c"].value
        assert period["temperature"].variance == 0.5**2
    assert period[TRUTH + "oil_temperature"].data == published["temperature_c"].exact


def test_a_lockstep_node_publishes_the_headless_runs_impaired_values(lockstep_node):
    periods = 40
    controller, _ = lockstep_node(*ros_args({**START, **IMPAIRMENTS}), state_topics=TOPICS)
    recorder = PeriodRecorder(controller)
    for k in range(1, periods + 1):
        controller.publish("normal_force", ramp(k))
        recorder.step()
    expected = headless_periods(load_params(None, {**START, **IMPAIRMENTS}),
                                scenario([ramp(k) for k in range(periods + 1)]))
    assert len(expected) == periods + 1  # t = 0 too: the node draws it, publishes it not
    for period, want in zip(recorder.periods, expected[1:], strict=True):
        assert_period_equals(period, want)
    # The effects show: quantised speeds, a held torque, drops on both dropping topics, the
    # stuck temperature from 15 ms on.
    velocities = [p["joint_states"].velocity[0] for p in recorder.periods if "joint_states" in p]
    assert all(v / SPEED_QUANTUM == pytest.approx(round(v / SPEED_QUANTUM), abs=1e-9)
               for v in velocities)
    # Held for 3 periods from period 0 (samples 3-5 alike), 2 periods late: periods 5-7.
    torques = [p["clutch_torque"].data for p in recorder.periods]
    assert torques[3] != torques[4] == torques[5] == torques[6] != torques[7]
    assert 0 < sum("joint_states" not in p for p in recorder.periods) < periods
    stuck = [p["temperature"].temperature for p in recorder.periods[15:] if "temperature" in p]
    assert len(set(stuck)) == 1 and len(stuck) > 5
    # With publish_truth, each linked topic's exact message of every period, on time.
    for k, period in enumerate(recorder.periods, start=1):
        exact_joints = period[EXACT + "joint_states"]
        assert stamp_ns(exact_joints) == stamp_ns(period[EXACT + "temperature"]) == k * 1_000_000
        assert exact_joints.velocity[0] == period[TRUTH + "speed_sensor"].data
        assert period[EXACT + "clutch_torque"].data == period[TRUTH + "torque_estimate"].data
        assert (period[EXACT + "temperature"].temperature
                == period[TRUTH + "oil_temperature"].data)


def test_reset_and_a_tick_of_several_periods_publish_what_period_by_period_runs_do(
        lockstep_node):
    """~/reset at 20 ms: the stuck sensor unsticks (its stuck_at has passed: it stays
    unstuck), the torque's delay queue refills with the reset's sample; then a node stepping
    five periods a call publishes the period-by-period run's every fifth period."""
    params = {**START, **IMPAIRMENTS}
    single, _ = lockstep_node(*ros_args(params), state_topics=TOPICS)
    batched, _ = lockstep_node(*ros_args(params), "-p", "sim.periods_per_step:=5",
                               state_topics=TOPICS)
    singles, batches = PeriodRecorder(single), PeriodRecorder(batched)
    # A call of five periods applies what arrived after its first period, held over the
    # call: its period-by-period run has a staircase.
    staircase = [ramp(k - (k - 1) % 5) if k else 0.0 for k in range(41)]
    for k in range(1, 41):
        if k == 21:
            for controller in (single, batched):
                assert controller.call("reset").success
        single.publish("normal_force", ramp(k))
        singles.step()
        if k % 5 == 1:
            batched.publish("normal_force", staircase[k])
        if k % 5 == 0:
            batches.step()
    reset = [{"time": 0.021, "action": "reset"}]
    expected = headless_periods(load_params(None, params),
                                scenario([ramp(k) for k in range(41)], reset))
    for period, want in zip(singles.periods, expected[1:], strict=True):
        assert_period_equals(period, want)
    by_period = headless_periods(load_params(None, params), scenario(staircase, reset))
    for period, want in zip(batches.periods, by_period[5::5], strict=True):
        assert_period_equals(period, want)
    # After the reset the torque's queue restarts full of the reset period's sample.
    after_reset = [p["clutch_torque"].data for p in singles.periods[20:23]]
    assert after_reset == [expected[21][1]["clutch_torque"].exact] * 3
    temperatures = {p["temperature"].temperature for p in singles.periods[21:]
                    if "temperature" in p}
    assert len(temperatures) > 3  # no longer stuck


def dropped_periods(seed: int, name: str, rate: float, periods: int) -> list[bool]:
    """Whether the command link drops what it received in each of its periods."""
    stream = ImpairmentStream(seed, name)
    return [stream.uniform(k) < rate for k in range(periods)]


FORCE_LINK = {"impairments.names": ["force_link"], "impairments.force_link.topic": "normal_force",
              "impairments.force_link.delay": 0.003, "impairments.force_link.drop_rate": 0.25,
              "impairments.force_link.seed": 7}


def test_a_delayed_dropping_command_link_applies_a_ramp_as_its_closed_form(lockstep_node):
    """Fed 10 k N before step k, a link of delay d and drop rate p applies at period n the
    newest value sent at a period j <= n - d whose uniform was not below p (0 N before)."""
    periods, delay = 60, 3
    controller, _ = lockstep_node(*ros_args(FORCE_LINK), state_topics={
        "applied_normal_force": Float64, DROPPED: DiagnosticArray})
    applied = []
    for k in range(1, periods + 1):
        controller.publish("normal_force", 10.0 * k)
        applied.append(controller.step()["applied_normal_force"].data)
    # The link's period 0 is the start (t = 0, nothing sent), period k the k-th step's.
    dropped = dropped_periods(7, "force_link", 0.25, periods + 1)
    assert 5 < sum(dropped) < 30
    for n, force_n in enumerate(applied, start=1):
        delivered = [j for j in range(1, n - delay + 1) if not dropped[j]]
        assert force_n == (10.0 * delivered[-1] if delivered else 0.0), n


JOINTS = ("base_shaft", "follower_shaft", "clutch_actuator")  # ros2_control's layout
JOINT_LINK = {"impairments.names": ["joint_link", "force_sensor"],
              "impairments.joint_link.topic": "joint_commands",
              "impairments.joint_link.delay": 0.003, "impairments.joint_link.drop_rate": 0.25,
              "impairments.joint_link.seed": 7,
              "impairments.force_sensor.topic": "joint_commands",
              "impairments.force_sensor.field": "effort",
              "impairments.force_sensor.joint": "clutch_actuator",
              "impairments.force_sensor.noise_std": 2.0, "impairments.force_sensor.seed": 9,
              "joints.effort_command_joints": ["base_shaft", "clutch_actuator"]}


def test_joint_commands_go_through_their_value_effects_then_their_link(lockstep_node,
                                                                      tmp_path):
    """ros2_control's message, fed the actuator effort 10 k N and the base torque k N m before
    step k: at period n the node applies the newest message received at a period
    j <= n - d that the link kept, its actuator effort with the noise of period j (the
    force sensor's own stream), its torque as sent; the bag holds the messages as applied
    and a command_dropped event per drop, and re-simulates bit for bit."""
    periods, delay, bag = 40, 3, tmp_path / "bag"
    controller, process = lockstep_node(
        *ros_args(JOINT_LINK), "-p", "record.enabled:=true", "-p", f"record.path:={bag}",
        state_topics={"applied_normal_force": Float64, DROPPED: DiagnosticArray})
    applied = []
    for k in range(1, periods + 1):
        controller.publish_joint_commands(JOINTS, (float(k), 10.0 * k))
        applied.append(controller.step()["applied_normal_force"].data)
    controller.close()
    process.stop()
    dropped = dropped_periods(7, "joint_link", 0.25, periods + 1)
    noise = ImpairmentStream(9, "force_sensor")
    assert 3 < sum(dropped[1:]) < 25
    sent = {j: 10.0 * j + 2.0 * noise.normal(j) for j in range(1, periods + 1)}
    for n, force_n in enumerate(applied, start=1):
        delivered = [j for j in range(1, n - delay + 1) if not dropped[j]]
        assert force_n == (sent[delivered[-1]] if delivered else 0.0), n
    recorded = read_bag(bag)
    messages = recorded.messages("/clutch/joint_commands")
    kept = [j for j in range(1, periods - delay + 1) if not dropped[j]]
    assert [list(m.message.effort) for m in messages] == [[float(j), sent[j]] for j in kept]
    assert [m.log_time_ns for m in messages] == [to_ns((j + delay) * PERIOD_S) for j in kept]
    events = [json.loads(m.message.data) for m in recorded.messages("/clutch/clutch_sim/events")]
    assert events.count({"action": "command_dropped", "impairment": "joint_link"}) == sum(
        dropped[1:periods + 1])
    comparison = resimulate(load_run(bag))
    assert comparison.largest == 0.0, comparison.format()


@pytest.mark.parametrize("trigger", ["normal_force", "joint_commands"])
def test_a_dropped_trigger_still_advances_a_triggered_node_one_period(lockstep_node, trigger):
    periods, delay = 40, 2
    link = {**FORCE_LINK, "impairments.force_link.delay": 0.002,
            "impairments.force_link.topic": trigger, "sim.trigger_topic": trigger}
    controller, _ = lockstep_node(*ros_args(link), mode="triggered", state_topics={
        "joint_states": JointState, "applied_normal_force": Float64})
    received = controller.received
    controller.spin_until(lambda: received["joint_states"], 20.0, "the state at t = 0")
    applied = []
    for k in range(1, periods + 1):
        if trigger == "joint_commands":  # the actuator's effort alone (the default layout)
            controller.publish_joint_commands(JOINTS, (10.0 * k,))
        else:
            controller.publish("normal_force", 10.0 * k)
        controller.spin_until(lambda count=k: all(len(received[topic]) > count
                                                  for topic in received), 20.0, "a period")
        applied.append(received["applied_normal_force"][-1].data)
    assert [stamp_ns(m) for m in received["joint_states"]] == [
        to_ns(k * PERIOD_S) for k in range(periods + 1)]
    # The triggered start has no command period: trigger k is the link's period k - 1.
    dropped = dropped_periods(7, "force_link", 0.25, periods)
    assert any(dropped)
    for n, force_n in enumerate(applied, start=1):
        delivered = [k for k in range(1, n - delay + 1) if not dropped[k - 1]]
        assert force_n == (10.0 * delivered[-1] if delivered else 0.0), n


@pytest.mark.parametrize("reset", [False, True])
def test_a_stuck_command_fires_at_its_time_unless_a_reset_applies_then(lockstep_node, reset,
                                                                       tmp_path):
    """A command stuck_at 5 ms keeps the value of that period from then on, a sensor_stuck
    event in the bag at that tick; a ~/reset that applies at that very tick (called before
    the 5th step) disarms it, as the headless run's reset at 5 ms does (only a stuck_at
    later than the reset fires again). Re-simulated, the bag gives its events again."""
    stuck = {"impairments.names": ["force_sensor"],
             "impairments.force_sensor.topic": "normal_force",
             "impairments.force_sensor.field": "data",
             "impairments.force_sensor.stuck_at": 0.005}
    bag = tmp_path / "bag"
    controller, process = lockstep_node(
        *ros_args(stuck), "-p", "record.enabled:=true", "-p", f"record.path:={bag}",
        state_topics={"applied_normal_force": Float64})
    applied = []
    for k in range(1, 11):
        if reset and k == 5:
            controller.call("reset")
        controller.publish("normal_force", 10.0 * k)
        applied.append(controller.step()["applied_normal_force"].data)
    controller.close()
    process.stop()
    assert applied == [10.0 * k if reset or k <= 5 else 50.0 for k in range(1, 11)]

    def stuck_events(bag_dir):
        return [(m.log_time_ns, json.loads(m.message.data))
                for m in read_bag(bag_dir).messages("/clutch/clutch_sim/events")
                if json.loads(m.message.data)["action"] == "sensor_stuck"]
    assert stuck_events(bag) == ([] if reset else [
        (to_ns(0.005), {"action": "sensor_stuck", "impairment": "force_sensor"})])
    again = tmp_path / "again"
    result = run_cli("resimulate", str(bag), "--record", str(again), timeout_s=120)
    assert result.returncode == 0 and "bit-identical" in result.stdout, result.stdout
    assert stuck_events(again) == stuck_events(bag)
    tally = review(load_run(bag)).to_dict()["impairments"]
    assert tally == {"force_sensor": {"dropped": 0, "stuck_at_s": [] if reset else [0.005]}}


def test_live_settings_apply_from_the_next_period_and_fixed_ones_are_refused(lockstep_node):
    speed = {name: value for name, value in IMPAIRMENTS.items()
             if name.startswith("impairments.speed_sensor.")}
    speed.pop("impairments.speed_sensor.quantization")
    params = {**START, "impairments.names": ["speed_sensor"], **speed,
              "impairments.publish_truth": True}
    truth = TRUTH + "speed_sensor"
    controller, _ = lockstep_node(*ros_args(params), state_topics={
        "joint_states": JointState, truth: Float64})

    def steps(count: int) -> list[tuple[float, float]]:
        states = [controller.step() for _ in range(count)]
        return [(s["joint_states"].velocity[0], s[truth].data) for s in states]
    before = steps(5)
    result = set_double(controller, "impairments.speed_sensor.bias", 5.0)
    assert result.successful, result.reason
    after = steps(5)
    # The same noise draws (period 0's at the start): only the bias moved.
    stream = ImpairmentStream(1, "speed_sensor")
    normals = [stream.normal(k) for k in range(1, 11)]
    assert [value for value, _ in before] == [
        exact + 0.2 + 0.5 * z for (_, exact), z in zip(before, normals[:5], strict=True)]
    assert [value for value, _ in after] == [
        exact + 5.0 + 0.5 * z for (_, exact), z in zip(after, normals[5:], strict=True)]
    refused = controller.set_parameter("impairments.speed_sensor.seed", ParameterValue(
        type=ParameterType.PARAMETER_INTEGER, integer_value=9))
    assert not refused.successful and "read-only" in refused.reason
    # drop_rate on an impairment that started without a link would drop nothing.
    no_link = set_double(controller, "impairments.speed_sensor.drop_rate", 0.5)
    assert not no_link.successful
    assert no_link.reason.startswith("parameter 'impairments.speed_sensor.drop_rate'")
    assert "had a delay or a drop_rate at start" in no_link.reason
    out_of_range = set_double(controller, "impairments.speed_sensor.noise_std", -1.0)
    assert not out_of_range.successful
    assert "impairments.speed_sensor.noise_std" in out_of_range.reason


def test_diagnostics_warn_of_an_impaired_run_with_each_links_drops(lockstep_node):
    controller, _ = lockstep_node(*ros_args({**START, **FORCE_LINK}), state_topics={
        "applied_normal_force": Float64, DROPPED: DiagnosticArray})
    for k in range(1, 21):
        controller.publish("normal_force", 10.0 * k)
        controller.step()
    drops = dropped_periods(7, "force_link", 0.25, 21)
    dropped = sum(drops[1:])  # period 0, the start, received nothing
    waiting = sum(not drop for drop in drops[18:])  # received in the last 3 periods
    node = "/clutch/clutch_sim: impairments"

    def status():
        statuses = [s for m in controller.diagnostics for s in m.status if s.name == node]
        return statuses[-1] if statuses else None
    controller.spin_until(lambda: status() is not None and {
        v.key: v.value for v in status().values}.get("force_link.dropped") == str(dropped),
        10.0, "the impairments status")
    assert status().level == b"\x01" and status().message == "impaired run"
    assert {v.key: v.value for v in status().values}["force_link.queue_length"] == str(waiting)


def test_live_values_keep_the_starts_rules(lockstep_node):
    """A Bool takes stuck_at only; a triggered node's joint_states never drops (its
    controller answers it): refused live as at start."""
    link = {"impairments.names": ["lock_sensor", "joint_link"],
            "impairments.lock_sensor.topic": "locked", "impairments.lock_sensor.field": "data",
            "impairments.lock_sensor.stuck_at": 1.0,
            "impairments.joint_link.topic": "joint_states",
            "impairments.joint_link.delay": 0.002}
    controller, _ = lockstep_node(*ros_args(link), mode="triggered",
                                  state_topics={"joint_states": JointState})
    biased = set_double(controller, "impairments.lock_sensor.bias", 0.5)
    assert not biased.successful and "impairments.lock_sensor" in biased.reason
    dropping = set_double(controller, "impairments.joint_link.drop_rate", 0.5)
    assert not dropping.successful and "triggered" in dropping.reason


def test_a_command_link_ends_a_period_at_every_boundary_of_a_batched_step(lockstep_node):
    """Five periods a ~/step (publishing the last): a command sent before call k is
    judged in the link's period 5(k - 1) + 1 and delivered 3 periods later, within the same
    call, whose tick applies it at its end (a tick applies commands at its end): so the
    state after call n has the newest command not dropped of calls 1 to n."""
    calls, per_call = 20, 5
    controller, _ = lockstep_node(*ros_args(FORCE_LINK), "-p",
                                  f"sim.periods_per_step:={per_call}",
                                  state_topics={"applied_normal_force": Float64})
    applied = []
    for k in range(1, calls + 1):
        controller.publish("normal_force", 10.0 * k)
        applied.append(controller.step()["applied_normal_force"].data)
    dropped = dropped_periods(7, "force_link", 0.25, per_call * calls + 1)
    judged = {k: per_call * (k - 1) + 1 for k in range(1, calls + 1)}
    assert any(dropped[period] for period in judged.values())
    for n, force_n in enumerate(applied, start=1):
        delivered = [k for k in range(1, n + 1)
                     if not dropped[judged[k]] and judged[k] + 3 <= per_call * n]
        assert force_n == (10.0 * delivered[-1] if delivered else 0.0), n
