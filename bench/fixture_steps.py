#!/usr/bin/env python3
"""Stepping a lockstep node through the clutch_plant fixture (msg_adapters.testing), side by
side with plain rclpy clients, and the triggered mode's closed loop against the message
round trip, all in one run and one process tree.

Cases, every one measured by the same timing code, alternating in each round:

* (a) the floor, a ~/step call and the state it publishes: a client written as a newcomer
  would (SingleThreadedExecutor, ``spin_until_future_complete``, then ``spin_once`` until
  joint_states arrives), and the best plain client (one rcl wait set, messages taken raw)
  waiting for joint_states alone and for every state topic;
* (b) one period per ``plant.step()`` through the fixture;
* (c) many periods per ``plant.step(n)``: the last state only (one tick of n periods), at
  the default 10 kHz step and at ``sim.step_rate`` 1 kHz (one plant step per period), and
  with every state published (``every_period=True``); beside them the plant alone (the
  session ticking n periods in-process), which bounds the first two;
* (d) the triggered mode's closed loop with a Python controller process
  (``triggered_controller.py``, one normal_force per joint_states), through the fixture and
  with nobody observing (also at ``sim.step_rate`` 1000, one plant step a period), against
  its floor: the same controller answered by
  ``echo_node.py --states``, which sends back a triggered node's state messages of a period
  (same topics, sizes, QoS and order) with no plant behind them, with an observer on every
  state topic (the fixture's own receiver, in this process) and with nobody observing.
  Beside it, two Python processes passing one Float64 back and forth
  (``triggered_controller.py --round-trip`` and ``echo_node.py``).

Prints a table of medians over the rounds and each target with PASS or MISS::

    python bench/fixture_steps.py --rounds 5
    python bench/fixture_steps.py --rounds 5 --loop-only  # (d) alone
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.config.params_file import load_params
from clutch_sim.run.session import Session
from msg_adapters.messages.state_messages import STATE_TYPES
from msg_adapters.testing import SimulatedPlant, lease_domain_id
from msg_adapters.testing.link import PlantLink
from msg_adapters.testing.processes import ManagedProcess, ros_child_env
from msg_adapters.testing.receivers import BackgroundReceiver

BENCH = Path(__file__).resolve().parent
NAMESPACE = "/clutch"
STEP_SERVICE = f"{NAMESPACE}/clutch_sim/step"
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
SETTLE_S = 0.3  # the node's side of the service (test/node_harness.py SERVICE_SETTLE_S)
TIMEOUT_S = 30.0
STEP_TARGET = 0.8  # (b) and (d): of the floor
MANY_TARGET = 20_000  # (c), periods/s with the last state only


def node_command(*ros_args: str) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
            f"__ns:={NAMESPACE}", *ros_args]


def wait(condition, what: str, timeout_s: float = TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.01)


class PlainNode:
    """A lockstep node for a plain client, on a leased domain, and the client's context."""

    def __init__(self, log_dir: Path, name: str):
        self.lease = lease_domain_id()
        self.process = ManagedProcess(name, node_command("-p", "sim.mode:=lockstep"),
                                      ros_child_env(self.lease.domain_id), log_dir)

    def context(self) -> rclpy.Context:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.lease.domain_id, args=[],
                   signal_handler_options=SignalHandlerOptions.NO)
        return context

    def stop(self) -> None:
        self.process.stop()
        self.lease.release()


class NewcomerClient:
    """~/step as a newcomer writes it: the default executor, spin_until_future_complete,
    then spin_once until the state arrives."""

    def __init__(self, plain: PlainNode):
        self.context = plain.context()
        self.node = rclpy.create_node("newcomer", context=self.context)
        self.states = []
        self.node.create_subscription(JointState, f"{NAMESPACE}/joint_states",
                                      self.states.append, RELIABLE)
        self.client = self.node.create_client(Trigger, STEP_SERVICE)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        wait(lambda: self.client.service_is_ready()
             and self.node.count_publishers(f"{NAMESPACE}/joint_states"), "the newcomer's node")
        time.sleep(SETTLE_S)

    def step(self) -> None:
        seen = len(self.states)
        self.executor.spin_until_future_complete(self.client.call_async(Trigger.Request()))
        while len(self.states) == seen:
            self.executor.spin_once(timeout_sec=1.0)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class WaitSetClient:
    """The best plain client we could build: one rcl wait set, raw takes; a step is done
    when its answer and a new message on every topic of `topics` are in. It sleeps until
    joint_states (the node publishes it last) and takes the rest without waiting: a wake-up
    costs tens of microseconds, one per message would cost several hundred per period."""

    def __init__(self, plain: PlainNode, topics: dict[str, type]):
        self.context = plain.context()
        self.node = rclpy.create_node("floor", context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.subscriptions = {topic: self.node.create_subscription(
            kind, f"{NAMESPACE}/{topic}", lambda _: None, RELIABLE, raw=True)
            for topic, kind in topics.items()}
        self.client = self.node.create_client(Trigger, STEP_SERVICE)
        self.wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 1, 0, 0,
                                       self.context.handle)
        wait(lambda: self.client.service_is_ready()
             and all(s.get_publisher_count() for s in self.subscriptions.values()),
             "the floor's node")
        time.sleep(SETTLE_S)

    def step(self) -> None:
        client, wait_set = self.client.handle, self.wait_set
        client.send_request(Trigger.Request())
        answered, missing = False, dict(self.subscriptions)
        while missing or not answered:
            wait_set.clear_entities()
            last = missing.get("joint_states")
            for subscription in [last] if last else missing.values():
                wait_set.add_subscription(subscription.handle)
            if not answered:
                wait_set.add_client(client)
            wait_set.wait(int(TIMEOUT_S * 1e9))
            for topic, subscription in list(missing.items()):
                if subscription.handle.take_message(subscription.msg_type, True) is not None:
                    del missing[topic]
            if not answered and client.take_response(Trigger.Response)[0] is not None:
                answered = True

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def rate(call, calls: int, periods_per_call: int = 1) -> float:
    """Periods per second over `calls` calls of `call` (the one timing code of every case)."""
    start_s = time.perf_counter()
    for _ in range(calls):
        call()
    return calls * periods_per_call / (time.perf_counter() - start_s)


def rates_side_by_side(calls: dict[str, object], count: int, blocks: int = 10) -> dict:
    """`rate` of each call, the calls taking turns in `blocks` blocks, so that the machine's
    speed, which drifts from second to second here, weighs on each alike."""
    seconds = dict.fromkeys(calls, 0.0)
    per_block = max(1, count // blocks)
    for _ in range(blocks):
        for name, call in calls.items():
            seconds[name] += per_block / rate(call, per_block)
    return {name: blocks * per_block / spent for name, spent in seconds.items()}


def plant_alone(step_rate_hz: float, periods: int, calls: int) -> float:
    """The session alone, in-process, ticking `periods` periods per call."""
    session = Session(load_params(None, {"sim.step_rate": step_rate_hz}))
    session.tick()
    return rate(lambda: session.tick(periods), calls, periods)


def controller_command(round_trip: bool, warmup_s: float) -> list[str]:
    return [sys.executable, str(BENCH / "triggered_controller.py"), "--namespace", NAMESPACE,
            "--warmup", str(warmup_s), *(["--round-trip"] if round_trip else [])]


def counted(controller: ManagedProcess, window_s: float, warmup_s: float,
            stop_other, *others: ManagedProcess) -> float:
    """Once the loop runs, let it run, stop it and read the controller's count: answers
    per second."""
    deadline = time.monotonic() + TIMEOUT_S
    while "looping" not in controller.stdout_path.read_text():
        for process in (controller, *others):
            process.check_running("the loop to start")
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {TIMEOUT_S:g} s waiting for the loop to start")
        time.sleep(0.05)
    time.sleep(warmup_s + window_s)
    controller.stop()
    lines = controller.stdout_path.read_text().strip().splitlines()
    stop_other()
    if not lines:
        raise RuntimeError(f"the controller printed nothing; stderr:\n"
                           f"{controller.stderr_tail()}")
    report = json.loads(lines[-1])
    if report["answers"] < 2:
        raise RuntimeError(f"the loop did not run: {report}; controller stderr:\n"
                           f"{controller.stderr_tail()}")
    return (report["answers"] - 1) / report["span_s"]


def round_trip_rate(log_dir: Path, args) -> float:
    lease = lease_domain_id()
    env = ros_child_env(lease.domain_id)
    echo = ManagedProcess("echo", [sys.executable, str(BENCH / "echo_node.py"), "--namespace",
                                   NAMESPACE], env, log_dir)
    controller = ManagedProcess("pinger", controller_command(True, args.warmup), env, log_dir)
    try:
        return counted(controller, args.window, args.warmup, echo.stop, echo)
    finally:
        echo.stop()
        lease.release()


def state_echo_rate(log_dir: Path, args, observed: bool) -> float:
    """The triggered loop's floor: the controller against a period's state messages echoed,
    with the fixture's receiver observing every state topic or nobody."""
    lease = lease_domain_id()
    env = ros_child_env(lease.domain_id)
    echo = ManagedProcess("state_echo", [sys.executable, str(BENCH / "echo_node.py"),
                                         "--namespace", NAMESPACE, "--states"], env, log_dir)
    link = receiver = None
    try:
        if observed:  # as SimulatedPlant(mode="triggered") observes a node
            link = PlantLink(lease.domain_id, NAMESPACE, "bench_echo", STATE_TYPES, (), (),
                             transient_local=True)
            receiver = BackgroundReceiver(link, [echo])
            receiver.wait_until(lambda: all(map(len, link.records.values())), TIMEOUT_S,
                                "the echo's first state on every topic")
        controller = ManagedProcess("controller", controller_command(False, args.warmup),
                                    env, log_dir)
        return counted(controller, args.window, args.warmup, echo.stop, echo)
    finally:
        echo.stop()
        if receiver is not None:
            receiver.close()
            link.close()
        lease.release()


def triggered_rate(log_dir: Path, args, observed: bool, step_rate_hz: float = 10_000.0
                   ) -> float:
    """The closed loop, with the fixture observing every state topic or nobody; the plant
    stepping at `step_rate_hz` (nobody observing)."""
    command = controller_command(False, args.warmup)
    if observed:
        plant = SimulatedPlant(mode="triggered", controller=command)
        try:
            return counted(plant.controller, args.window, args.warmup, plant.stop, plant.node)
        finally:
            plant.stop()
    lease = lease_domain_id()
    env = ros_child_env(lease.domain_id)
    node = ManagedProcess("triggered_node", node_command(
        "-p", "sim.mode:=triggered", "-p", f"sim.step_rate:={step_rate_hz}"), env, log_dir)
    controller = ManagedProcess("controller", command, env, log_dir)
    try:
        return counted(controller, args.window, args.warmup, node.stop, node)
    finally:
        node.stop()
        lease.release()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--calls", type=int, default=1000, help="one-period calls per case")
    parser.add_argument("--newcomer-calls", type=int, default=300,
                        help="calls of the newcomer's client (it slows down as it goes)")
    parser.add_argument("--many", type=int, default=20_000, help="periods per step(n)")
    parser.add_argument("--many-calls", type=int, default=5)
    parser.add_argument("--every", type=int, default=2_000,
                        help="periods per step(n, every_period=True)")
    parser.add_argument("--window", type=float, default=3.0, help="closed-loop window [s]")
    parser.add_argument("--warmup", type=float, default=1.0, help="closed-loop warm-up [s]")
    parser.add_argument("--loop-only", action="store_true",
                        help="only the triggered loop's cases, (d)")
    args = parser.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # rcl reads it at init
    log_dir = Path(tempfile.mkdtemp(prefix="fixture_steps_"))
    if args.loop_only:
        cases: dict[str, list[float]] = {}
        for _ in range(args.rounds):
            for name, value in loop_rates(log_dir, args).items():
                cases.setdefault(name, []).append(value)
        report(cases, args)
        return 0
    plain = {name: PlainNode(log_dir, name) for name in ("newcomer", "joint_states", "all")}
    plant = SimulatedPlant()
    plant_1khz = SimulatedPlant(overrides={"sim.step_rate": 1000.0})
    floors = {"joint_states": WaitSetClient(plain["joint_states"],
                                            {"joint_states": JointState}),
              "all": WaitSetClient(plain["all"], STATE_TYPES)}
    cases: dict[str, list[float]] = {}

    def measure(name: str, value: float) -> None:
        cases.setdefault(name, []).append(value)

    try:
        for case in (*floors.values(), plant):  # first calls are slow: not measured
            rate(case.step, args.calls // 10 + 1)
        for _ in range(args.rounds):
            newcomer = NewcomerClient(plain["newcomer"])
            measure("newcomer", rate(newcomer.step, args.newcomer_calls))
            newcomer.close()
            plant.step()  # back to one period per ~/step: a parameter change, not timed
            for name, value in rates_side_by_side(
                    {"floor_js": floors["joint_states"].step, "floor_all": floors["all"].step,
                     "fixture_1": plant.step}, args.calls).items():
                measure(name, value)
            measure("many", rate(lambda: plant.step(args.many), args.many_calls, args.many))
            measure("many_1khz", rate(lambda: plant_1khz.step(args.many), args.many_calls,
                                      args.many))
            measure("every", rate(lambda: plant.step(args.every, every_period=True), 1,
                                  args.every))
            measure("alone", plant_alone(10_000.0, args.many, args.many_calls))
            measure("alone_1khz", plant_alone(1_000.0, args.many, args.many_calls))
            for name, value in loop_rates(log_dir, args).items():
                measure(name, value)
    finally:
        for floor in floors.values():
            floor.close()
        for process in (plant, plant_1khz, *plain.values()):
            process.stop()
    report(cases, args)
    return 0


def loop_rates(log_dir: Path, args) -> dict[str, float]:
    """One round of (d): each floor just before the loop it bounds."""
    return {"round_trip": round_trip_rate(log_dir, args),
            "echo_observed": state_echo_rate(log_dir, args, observed=True),
            "triggered": triggered_rate(log_dir, args, observed=True),
            "echo_alone": state_echo_rate(log_dir, args, observed=False),
            "triggered_alone": triggered_rate(log_dir, args, observed=False),
            # One plant step a period: what the plant's ten steps cost the loop.
            "triggered_alone_1khz": triggered_rate(log_dir, args, observed=False,
                                                   step_rate_hz=1000.0)}


def report(cases: dict[str, list[float]], args) -> None:
    median = {name: statistics.median(values) for name, values in cases.items()}

    def ratio(name: str, reference: str) -> float:
        """Median over the rounds of the ratio within each round."""
        return statistics.median(value / base for value, base in zip(cases[name],
                                                                      cases[reference],
                                                                      strict=True))

    rows = [
        ("(a) newcomer: SingleThreadedExecutor, spin_until_future_complete", "newcomer",
         "floor_all"),
        ("(a) floor: wait set, joint_states only", "floor_js", "floor_all"),
        ("(a) floor: wait set, every state topic", "floor_all", "floor_all"),
        ("(b) fixture step()", "fixture_1", "floor_all"),
        (f"(c) fixture step({args.many}), last state only", "many", "alone"),
        (f"(c) fixture step({args.many}), last state only, sim.step_rate 1000", "many_1khz",
         "alone_1khz"),
        (f"(c) fixture step({args.every}, every_period=True)", "every", "many"),
        (f"(c) plant alone: Session.tick({args.many}), step 10 kHz", "alone", "alone"),
        (f"(c) plant alone: Session.tick({args.many}), step 1 kHz", "alone_1khz", "alone_1khz"),
        ("(d) one Float64 back and forth, 2 processes", "round_trip", "round_trip"),
        ("(d) floor: a period's state messages echoed, observer on every topic",
         "echo_observed", "echo_observed"),
        ("(d) triggered loop, Python controller, fixture observing", "triggered",
         "echo_observed"),
        ("(d) floor: a period's state messages echoed, nobody observing", "echo_alone",
         "echo_alone"),
        ("(d) triggered loop, Python controller, nobody observing", "triggered_alone",
         "echo_alone"),
        ("(d) the same, sim.step_rate 1000 (one plant step a period)", "triggered_alone_1khz",
         "echo_alone"),
    ]
    rows = [row for row in rows if row[1] in cases]  # --loop-only: (d) alone
    print(f"{args.rounds} round(s); periods (round trips) per second; ratio: to the case "
          "named, within each round, median")
    print(f"{'case':<70} {'median':>9} {'min':>9} {'max':>9} {'ratio':>6}  to")
    for label, name, reference in rows:
        values = cases[name]
        print(f"{label:<70} {median[name]:>9,.0f} {min(values):>9,.0f} {max(values):>9,.0f} "
              f"{ratio(name, reference):6.2f}  {reference}")
    if "fixture_1" in cases:
        stepping_verdicts(cases, median, ratio, args)
    for name, floor, who in (("triggered", "echo_observed", "through the fixture"),
                             ("triggered_alone", "echo_alone", "nobody observing")):
        loop = ratio(name, floor)
        print(f"(d) triggered loop, {who}, vs its floor: {loop:.2f} (target >= "
              f"{STEP_TARGET:.2f}): {verdict(loop >= STEP_TARGET)}; vs one Float64 back and "
              f"forth: {ratio(name, 'round_trip'):.2f}")


def stepping_verdicts(cases, median, ratio, args) -> None:
    """(b) and (c)."""
    one = ratio("fixture_1", "floor_all")
    print(f"(b) fixture step() vs the floor of every state topic: {one:.2f} (target >= "
          f"{STEP_TARGET:.2f}): {verdict(one >= STEP_TARGET)}; vs joint_states only: "
          f"{ratio('fixture_1', 'floor_js'):.2f}")
    for name, bound, what in (("many", "alone", "10 kHz step"),
                              ("many_1khz", "alone_1khz", "sim.step_rate 1000")):
        print(f"(c) step({args.many}), last state only, {what}: {median[name]:,.0f} periods/s "
              f"(target >= {MANY_TARGET:,}): {verdict(median[name] >= MANY_TARGET)}; the plant "
              f"alone does {median[bound]:,.0f}: {ratio(name, bound):.2f} of it")
    print(f"(c) every state published: {median['every']:,.0f} periods/s, "
          f"{1 / ratio('every', 'many'):.1f} x slower than the last state only")


def verdict(met: bool) -> str:
    return "PASS" if met else "MISS"


if __name__ == "__main__":
    sys.exit(main())
