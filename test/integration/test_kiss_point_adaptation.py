"""The engagement controller's hydraulic mode learning its kiss point, through the
clutch_plant fixture in triggered lockstep: the controller is its own process and drives
time with its pressure commands; the test re-arms it through its own services, resets the
plant between engagements and reads every period back from the plant's bag.

Five engagements per clutch, each from the initial state (200 rad/s of slip): a new clutch
with warm oil (the baseline, the clutch the controller is calibrated for), one worn by
0.5 mm (its kiss point 0.5 mm further out, against a stiffer return spring: a longer fill to
a higher kiss pressure) and a new one with cold oil (the same kiss pressure, filled 3.8 times
slower). First torque and lock are measured on the plant (its `engaged` and `locked` flags),
in simulated time from the engagement request, which is the state the controller answers
with its first fill command."""

import os
import subprocess
import sys
import time
from contextlib import contextmanager
from typing import NamedTuple

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.control.electromechanical_engagement import ApproachSettings

# One worker runs them all, in order, so the baseline is measured once and serves all.
pytestmark = pytest.mark.xdist_group("kiss_point_adaptation")

CYCLES = 5
PLANT = {"initial.base_speed": 200.0}
COMMANDS = {"hydraulic": "pressure_command", "electromechanical": "position_command"}
CLUTCHES = {
    "new": {},
    "worn": {"actuator.initial_wear": 0.0005},
    "cold": {"actuator.hydraulic.oil_temperature": 253.15},
}
# A cycle: the fill (0.1 s), the 0.3 s profile, and some holding before the next release.
CYCLE_S = 0.5
RELEASE_S = 0.2
CALL_TIMEOUT_S = 10.0
RESEND_AFTER_S = 2.0  # a service reply can be lost while the server matches our client
LATER_UNADAPTED_S = 0.010  # the wear and the cold show: the first torque this much later
FIRST_TORQUE_WITHIN_S = 0.005  # of the baseline's, once adapted
LOCK_WITHIN_S = 0.020


def controller_command(actuator: str = "hydraulic") -> list[str]:
    """An actuator mode, set for a triggered plant: its command acts from the state it
    answers (no latency), the middle of that period half a period ahead."""
    return [sys.executable, "-m", "msg_adapters.engagement_controller", "--ros-args",
            "-r", "__ns:=/clutch", "-p", f"actuator:={actuator}",
            "-p", "feedforward_lead_s:=0.0005", "-p", "command_latency_s:=0.0"]


@contextmanager
def _local_discovery():
    """Our participant discovers on this machine only, as the fixture's processes do."""
    before = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    try:
        yield
    finally:
        if before is None:
            del os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = before


class ControllerServices:
    """The controller's ~/engage and ~/release, called from a context of our own on the
    plant's domain."""

    def __init__(self, domain_id: int, prefix: str = "/clutch/engagement_controller"):
        self.context = rclpy.Context()
        with _local_discovery():
            rclpy.init(context=self.context, domain_id=domain_id, args=[],
                       signal_handler_options=SignalHandlerOptions.NO)
            self.node = Node("kiss_point_test", context=self.context,
                             start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients = {name: self.node.create_client(Trigger, f"{prefix}/{name}")
                        for name in ("engage", "release")}

    def call(self, name: str) -> str:
        """The service's answer; sent again while unanswered (both are idempotent)."""
        client, deadline = self.clients[name], time.monotonic() + CALL_TIMEOUT_S
        if not client.wait_for_service(timeout_sec=CALL_TIMEOUT_S):
            raise TimeoutError(f"no ~/{name} service within {CALL_TIMEOUT_S:g} s")
        while time.monotonic() < deadline:
            future = client.call_async(Trigger.Request())
            self.executor.spin_until_future_complete(future, timeout_sec=RESEND_AFTER_S)
            if future.done():
                response = future.result()
                assert response.success, response.message
                return response.message
        raise TimeoutError(f"no answer of ~/{name} within {CALL_TIMEOUT_S:g} s")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Cycle(NamedTuple):
    """One engagement as the plant recorded it, times from its request (s)."""

    request_s: float
    first_torque_s: float
    lock_s: float


def engagement_cycles(clutch_plant, overrides: dict, actuator: str = "hydraulic",
                      cycles: int = CYCLES) -> list[Cycle]:
    """Engagements of the controller on the plant with these overrides, ~/reset between
    them, the controller released meanwhile and re-armed after."""
    plant = clutch_plant(overrides={**PLANT, "actuator.model": actuator, **overrides},
                         mode="triggered", controller=controller_command(actuator),
                         timeout_s=60.0)
    services = ControllerServices(plant.domain_id)
    try:
        for cycle in range(cycles):
            if cycle:
                # Released long enough for the actuator to empty (the valve's lag is 20 ms),
                # the plant resets with 0 commanded, whichever state the reset meets.
                services.call("release")
                released_s = plant.state.time_s
                plant.wait_for(lambda state, until=released_s + RELEASE_S: (
                    state.time_s >= until), timeout_s=60.0)
                plant.reset()
                services.call("engage")
            # The controller answers every state, so time runs on: no later than now plus
            # a cycle, the engagement is over and holding.
            started_s = plant.state.time_s
            plant.wait_for(lambda state, until=started_s + CYCLE_S: state.time_s >= until,
                           timeout_s=60.0)
    finally:
        services.close()
        plant.stop()
    assert plant.controller_exit_code == 0
    return recorded_cycles(plant.bag, COMMANDS[actuator])


def recorded_cycles(bag, command: str) -> list[Cycle]:
    """Each engagement from the bag: its request is the first actuator command after the
    plant stood released (0; at the start, the first command), answering the state of the
    period before the one it triggers."""
    run = load_run(bag)
    period_s = 1.0 / run.params["sim.publish_rate"]
    samples = sorted(run.samples(), key=lambda sample: sample.time_s)
    requests, released = [], True
    for tick in run.ticks:
        values = [value for name, value in tick.commands if name == command]
        if not values:
            continue
        if released and values[0] > 0.0:
            requests.append(round(tick.time_ns * 1e-9 / period_s) - 1)
        released = values[-1] == 0.0
    cycles = []
    for request in requests:
        start_s = request * period_s
        after = [s for s in samples if s.time_s > start_s + 0.5 * period_s]
        first = next(s for s in after if s.engaged)
        lock = next(s for s in after if s.locked)
        cycles.append(Cycle(start_s, first.time_s - start_s, lock.time_s - start_s))
    return cycles


_measured: dict[str, list[Cycle]] = {}  # by clutch, for the tests of this process


def cycles_of(clutch_plant, clutch: str) -> list[Cycle]:
    """The clutch's engagements, run once per test process (the baseline serves every
    test of this module that runs in the same process)."""
    if clutch not in _measured:
        _measured[clutch] = engagement_cycles(clutch_plant, CLUTCHES[clutch])
        print(f"{clutch}: " + "; ".join(
            f"first torque {c.first_torque_s * 1e3:.1f} ms, lock {c.lock_s * 1e3:.1f} ms"
            for c in _measured[clutch]))
    return _measured[clutch]


def test_the_calibrated_controller_engages_a_new_clutch_alike_every_time(clutch_plant):
    cycles = cycles_of(clutch_plant, "new")
    assert len(cycles) == CYCLES, cycles
    baseline = cycles[0]
    assert [c.request_s for c in cycles] == sorted(c.request_s for c in cycles)
    assert baseline.request_s == 0.0  # the first engagement starts at the first state
    for cycle in cycles[1:]:
        assert abs(cycle.first_torque_s - baseline.first_torque_s) <= FIRST_TORQUE_WITHIN_S
        assert abs(cycle.lock_s - baseline.lock_s) <= LOCK_WITHIN_S


@pytest.mark.parametrize("clutch", ["worn", "cold"])
def test_the_controller_learns_the_kiss_point_within_five_engagements(clutch_plant, clutch):
    baseline = cycles_of(clutch_plant, "new")[0]
    cycles = cycles_of(clutch_plant, clutch)
    assert len(cycles) == CYCLES, cycles
    # Before it learns, the plant shows the difference: the first torque comes later.
    assert cycles[0].first_torque_s >= baseline.first_torque_s + LATER_UNADAPTED_S, cycles
    # By the fifth engagement (four lessons) it engages as it did the new clutch.
    last = cycles[-1]
    assert abs(last.first_torque_s - baseline.first_torque_s) <= FIRST_TORQUE_WITHIN_S, (
        last, baseline)
    assert abs(last.lock_s - baseline.lock_s) <= LOCK_WITHIN_S, (last, baseline)


def test_an_unknown_actuator_is_refused_by_name():
    result = subprocess.run([*controller_command(), "-p", "actuator:=pneumatic"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert ("actuator = 'pneumatic': must be one of '', 'hydraulic', 'electromechanical'"
            in result.stderr)


def test_the_electromechanical_mode_learns_a_worn_clutchs_kiss_point(clutch_plant):
    """Travel commands through the force curve: the worn clutch's kiss point 0.5 mm further
    out, approached at 10 mm/s, takes the first torque 37 ms past the planned kiss at
    100 ms; one lesson later it comes there."""
    cycles = engagement_cycles(clutch_plant, CLUTCHES["worn"], "electromechanical", 3)
    print("electromechanical, worn: " + "; ".join(
        f"first torque {c.first_torque_s * 1e3:.1f} ms, lock {c.lock_s * 1e3:.1f} ms"
        for c in cycles))
    planned_s = ApproachSettings().fill_time_s
    assert cycles[0].first_torque_s >= planned_s + LATER_UNADAPTED_S
    for cycle in cycles[1:]:
        assert abs(cycle.first_torque_s - planned_s) <= FIRST_TORQUE_WITHIN_S
    assert abs(cycles[2].lock_s - cycles[1].lock_s) <= 0.001
