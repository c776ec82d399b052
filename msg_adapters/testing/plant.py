"""A clutch_sim node under test, in its own process on a ROS domain of its own, and
everything a controller test does with it: publish commands, step, read the state and its
history, wait for a condition, trigger and reset faults, stop for sure."""

import inspect
import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from clutch_sim.config.impairments import PUBLISH_TRUTH
from clutch_sim.config.joints import shaft_joints
from clutch_sim.config.params_file import load_params
from clutch_sim.run.commands import command_defaults, state_impairment_items
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.plant_state import History, PlantState
from clutch_sim.run.recording_names import (
    IMPAIRMENT_TRUTH_PREFIX,
    impairment_truth_roles,
    linked_state_roles,
)
from msg_adapters.messages.state_messages import state_types
from msg_adapters.ros_parameters import override_argument
from msg_adapters.testing.decoding import StateDecoder
from msg_adapters.testing.domain_ids import lease_domain_id
from msg_adapters.testing.link import PlantLink
from msg_adapters.testing.processes import ManagedProcess, ros_child_env
from msg_adapters.testing.receivers import BackgroundReceiver, Receiver
from msg_adapters.testing.records import DropLog, Periods

MODES = ("lockstep", "triggered", "realtime")
NODE_NAME = "clutch_sim"
# With sim.publish_every_period a ~/step publishes each period's state; the node's state
# publishers keep their last 10 messages (node.py), so a ~/step of at most 10 periods can
# always resend one a reader missed. Longer runs go in calls of 10.
EVERY_PERIOD_CALL = 10
MAX_PERIODS_PER_STEP = 1_000_000  # sim.periods_per_step's maximum
RESEND_AFTER_S = 2.0  # an idempotent request unanswered this long is sent again


class PlantError(RuntimeError):
    """The plant refused or could not do what the test asked."""


class ServiceRefused(PlantError):
    """A service of the node answered success: false; the message is its reason."""


class PlantStopped(PlantError):
    """The plant stopped (a state beyond its limits, ...); `state` is the state published
    with the refusal. ~/reset restarts it."""

    def __init__(self, reason: str, state: PlantState):
        super().__init__(reason)
        self.state = state


class SimulatedPlant:
    """The clutch_sim node as a test's plant: started at construction, ready when the
    constructor returns, stopped by stop() (or leaving a `with` block).

    `params_file` and `overrides` ({name: value}) configure the node as `--params-file` and
    `-p` would; `mode` is 'lockstep' (the test steps it), 'triggered' (every message on
    sim.trigger_topic advances a period) or 'realtime'. `controller`: a command started
    once the node is ready, on the same domain with the same environment (`controller_env`
    added), stopped before the node. `bag`: a directory that must not exist yet, to record
    the run to. `domain_id`: None leases a free one for the plant's lifetime. Every wait
    gives up after `timeout_s`; stop() kills what has not exited `stop_timeout_s` after
    SIGINT."""

    def __init__(self, params_file: str | Path | None = None,
                 overrides: dict[str, object] | None = None, mode: str = "lockstep", *,
                 namespace: str = "/clutch", controller: list[str] | None = None,
                 controller_env: dict[str, str] | None = None, bag: str | Path | None = None,
                 domain_id: int | None = None, timeout_s: float = 30.0,
                 stop_timeout_s: float = 5.0, log_dir: str | Path | None = None):
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
        self.mode, self.namespace = mode, namespace.rstrip("/") or "/"
        self.timeout_s, self.stop_timeout_s = timeout_s, stop_timeout_s
        self.bag = None if bag is None else Path(bag)
        # The exact values of impaired fields for state.truth (no topic without impairments).
        node_overrides = {PUBLISH_TRUTH: True, **(overrides or {}), "sim.mode": mode}
        if self.bag is not None:
            if self.bag.exists():
                raise FileExistsError(f"bag directory {self.bag} already exists")
            node_overrides.update({"record.enabled": True, "record.path": str(self.bag)})
        # Refused here, with the node's own text, before any process starts.
        self.params = load_params(params_file, node_overrides)
        self.shaft_names = shaft_joints(self.params)
        driveline = self.params.driveline
        self.clutch_names = [] if driveline is None else [c.name for c in driveline.clutches]
        self.spring_names = [] if driveline is None else [s.name for s in driveline.springs]
        self.command_names = list(command_defaults(self.params))
        self.period_s = 1.0 / self.params["sim.publish_rate"]
        self._step_config = (self.params["sim.periods_per_step"],
                             self.params["sim.publish_every_period"])
        self.node_exit_code = self.controller_exit_code = None
        self._lease = None if domain_id is not None else lease_domain_id()
        self.domain_id = domain_id if domain_id is not None else self._lease.domain_id
        self._own_log_dir = log_dir is None
        self.log_dir = Path(tempfile.mkdtemp(prefix="clutch_plant_") if log_dir is None
                            else log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.node = self.controller = self._link = self._receiver = None
        self._stopped = False
        try:
            self._start(params_file, node_overrides, controller, controller_env or {})
        except BaseException:
            self.stop()
            raise

    def _start(self, params_file, node_overrides, controller, controller_env) -> None:
        types = state_types(self.params)
        # An impaired run's: the truth topics (with publish_truth) and the drop log.
        truth_roles = ({role.removeprefix(IMPAIRMENT_TRUTH_PREFIX): role
                        for role in impairment_truth_roles(self.params)}
                       if self.params[PUBLISH_TRUTH] else {})
        dropping = sorted(item.topic for item in state_impairment_items(self.params)
                          if item.drop_rate > 0.0)
        if self.mode == "realtime" and dropping:
            # A realtime node publishes before the fixture's readers match: the periods of a
            # dropping topic cannot be placed without every drop log from the first.
            raise ValueError(f"mode 'realtime': {', '.join(dropping)} drop messages "
                             "(impairments drop_rate): the fixture pairs the periods of such "
                             "a run in lockstep or triggered mode only")
        # In lockstep, which misses no period, every linked topic's periods are counted from
        # the first, so that a drop_rate set live on its link is paired too; otherwise those
        # dropping from the start (counting needs every ~/impairments/dropped since).
        drops = (DropLog(linked_state_roles(self.params) if self.mode == "lockstep"
                         else dropping)
                 if self.params.impairments else None)
        services = ["step", "reset", "reset_fault", "trigger_fault",
                    *(f"{c}/{s}" for c in self.clutch_names for s in ("trigger_fault",
                                                                       "reset_fault"))]
        # Ours first: discovery runs while the node's interpreter starts.
        self._link = PlantLink(self.domain_id, self.namespace, NODE_NAME,
                               {**types, **dict.fromkeys(truth_roles.values(), Float64)},
                               self.command_names, services,
                               transient_local=self.mode == "triggered", drops=drops)
        self._periods = Periods(self._link.records, drops)
        self._decoder = StateDecoder(types, self.shaft_names, self.spring_names, truth_roles)
        self._latest: tuple[int, PlantState] | None = None
        env = ros_child_env(self.domain_id)
        command = [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
                   f"__ns:={self.namespace}"]
        if params_file is not None:
            command += ["--params-file", str(params_file)]
        for name, value in node_overrides.items():
            command += ["-p", override_argument(name, value)]
        self.node = ManagedProcess("node", command, env, self.log_dir)
        receiver = (Receiver if self.mode == "lockstep" and controller is None
                    else BackgroundReceiver)
        self._receiver = receiver(self._link, [self.node])
        self._receiver.wait_until(lambda: not self._link.missing(), self.timeout_s,
                                  lambda: f"the node to come up: {self._link.missing()}")
        if self.bag is not None and not self.bag.is_dir():
            raise PlantError(f"the node is not recording to {self.bag}; its stderr:\n"
                             f"{self.node.stderr_tail()}")
        if controller is not None:
            self.controller = ManagedProcess("controller", controller,
                                             {**env, **controller_env}, self.log_dir)
            self._receiver.watched.append(self.controller)

    # Commands ------------------------------------------------------------------------------
    def publish(self, name: str, value: float) -> None:
        """Publish a Float64 command (N, N m; an actuator model's Pa or m) and wait until the
        node has acknowledged it, so the next step applies it. In triggered mode one on
        sim.trigger_topic advances a period: that one is not waited for (the period's state
        shows it arrived)."""
        if name not in self.command_names:
            raise ValueError(f"no command {name!r}: this plant takes "
                             f"{', '.join(self.command_names)}")
        self._publish(name, float(value))

    def publish_joint_commands(self, names: list[str], efforts: list[float],
                               positions: list[float] = ()) -> None:
        """A sensor_msgs/JointState on joint_commands, in ros2_control's layout
        (docs/ros2_control.md; `positions`: those of joints.position_command_joints),
        acknowledged like publish()."""
        self._publish(JOINT_COMMANDS_TOPIC, JointState(
            name=list(names), position=[float(p) for p in positions],
            effort=[float(e) for e in efforts]))

    def _publish(self, topic: str, message) -> None:
        triggers = self.mode == "triggered" and topic == self.params["sim.trigger_topic"]
        if not self._link.publish(topic, message, None if triggers else self.timeout_s):
            self._receiver.check_processes(f"the node to acknowledge {topic}")
            raise TimeoutError(f"timed out after {self.timeout_s:g} s waiting for the node to "
                               f"acknowledge {topic}")

    # Stepping -------------------------------------------------------------------------------
    def step(self, periods: int = 1, every_period: bool = False) -> PlantState:
        """Advance `periods` publish periods (lockstep) and return the state after them.
        The node does them in one ~/step that publishes only the last state, or with
        `every_period` publishes each period's state (in the history), in calls of
        EVERY_PERIOD_CALL periods. Raises PlantStopped if the plant stops."""
        if self.mode != "lockstep":
            raise PlantError(f"step() advances a lockstep plant; this one is {self.mode}")
        if periods < 1:
            raise ValueError(f"periods = {periods}: must be at least 1")
        per_call = EVERY_PERIOD_CALL if every_period else MAX_PERIODS_PER_STEP
        while periods:
            count = min(periods, per_call)
            self._configure_step(count, every_period)
            self._call_step(count, count if every_period else 1)
            periods -= count
        return self.state

    def _configure_step(self, periods: int, every_period: bool) -> None:
        if (periods, every_period) != self._step_config:
            changes = dict(zip(("sim.periods_per_step", "sim.publish_every_period"),
                               (periods, every_period), strict=True))
            before = dict(zip(changes, self._step_config, strict=True))
            self.set_parameters({name: value for name, value in changes.items()
                                 if value != before[name]})
            self._step_config = (periods, every_period)

    def _call_step(self, periods: int, published: int) -> None:
        """One ~/step, never sent twice (it would advance twice): done once its answer and
        the states it publishes are in."""
        link = self._link
        with self._receiver.reading():
            target = self._periods.last_seq() + published
        key = ("step", link.request("step", Trigger.Request()))
        self._receiver.wait_until(
            lambda: key in link.responses and self._periods.last_seq() >= target,
            self.timeout_s, lambda: f"~/step of {periods} period(s): "
            + ("the state it publishes" if key in link.responses else "its answer"), ("step",))
        response = link.responses.pop(key)
        if not response.success:
            raise PlantStopped(response.message, self.state)

    def step_until(self, predicate, max_periods: int, periods_per_step: int = 1) -> PlantState:
        """Step `periods_per_step` at a time until `predicate(state)` holds; returns that
        state, TimeoutError after `max_periods`."""
        for _ in range(0, max_periods, periods_per_step):
            state = self.step(periods_per_step)
            if predicate(state):
                return state
        raise TimeoutError(f"{describe(predicate)} did not hold within {max_periods} periods "
                           f"(t = {self.state.time_s:g} s)")

    # State ----------------------------------------------------------------------------------
    @property
    def state(self) -> PlantState:
        """The newest period every state topic has delivered."""
        with self._receiver.reading():
            latest = self._periods.latest()
            if latest is None:
                raise LookupError(self._no_state_yet())
            period, indexes = latest
            if self._latest is None or self._latest[0] != period:
                self._latest = (period, self._decode(period, indexes))
            return self._latest[1]

    def _no_state_yet(self) -> str:
        """Why there is no state to show yet."""
        drops = self._link.drops
        if drops is not None and drops.dropped:  # periods came, a topic not yet once
            never = sorted(role for role in drops.droppable
                           if not self._link.records[role].seqs)
            return (f"no state to show yet: the first periods dropped {', '.join(never)} "
                    "before any message of it arrived (impairments drop_rate); step again")
        return "no state received yet" + (
            ": a lockstep plant publishes its first at the first step()"
            if self.mode == "lockstep" else "")

    def _decode(self, period: int, indexes: dict[str, int]) -> PlantState:
        drops = self._link.drops
        dropped = frozenset() if drops is None else drops.dropped_in(period)
        return self._decoder.state(self._link.records, indexes, dropped)

    def history(self) -> History:
        """Every period received (every state topic's message of it), as numpy arrays,
        with how many periods between its first and last row it lacks."""
        with self._receiver.reading():
            periods, rows = self._periods.all()
            history = self._decoder.history(self._link.records, rows)
            return replace(history, missed_periods=Periods.missed(periods))

    def dropped_topics(self) -> dict[int, frozenset[str]]:
        """An impaired run's `~/impairments/dropped` of every period received: the period's
        stamp (ns) -> the state topics (roles: `joint_states`, `c1/clutch_torque`) the node
        dropped then; {} without impairments."""
        drops = self._link.drops
        if drops is None:
            return {}
        with self._receiver.reading():
            return dict(zip(drops.stamps_ns, drops.dropped, strict=True))

    def wait_for(self, predicate, timeout_s: float = 10.0) -> PlantState:
        """The first state, from the newest one on, for which `predicate(state)` holds
        (every period is tested, in order); TimeoutError naming the predicate after
        `timeout_s` s of wall time."""
        checked = [self._periods.last_seq() - 1]  # the newest is tested too
        found: list[PlantState] = []

        def holds() -> bool:
            start = max(checked[0] + 1, self._periods.first_seq())
            for seq in range(start, self._periods.last_seq() + 1):
                checked[0] = seq
                indexes = self._periods.indexes(seq)
                if indexes is not None:
                    state = self._decode(seq, indexes)
                    if predicate(state):
                        found.append(state)
                        return True
            return False

        def what() -> str:
            with_state = self._periods.latest() is not None
            newest = (f"; the newest state is of t = {self.state.time_s:g} s" if with_state
                      else "; no state received")
            idle = ("; a lockstep plant advances only when stepped" if self.mode == "lockstep"
                    and self.controller is None else "")
            return f"{describe(predicate)}{newest}{idle}"

        self._receiver.wait_until(holds, timeout_s, what)
        return found[0]

    # Services -------------------------------------------------------------------------------
    def trigger_fault(self, clutch: str | None = None) -> str:
        """The external fault trigger (of one driveline clutch); fires at the next tick.
        ServiceRefused if faults are not enabled or one is active."""
        return self._trigger(self._clutch_service("trigger_fault", clutch), resend=False)

    def reset_fault(self, clutch: str | None = None) -> str:
        return self._trigger(self._clutch_service("reset_fault", clutch), resend=True)

    def reset(self) -> str:
        """The initial state from the next tick; simulated time goes on."""
        return self._trigger("reset", resend=True)

    def set_parameters(self, values: dict[str, object]) -> None:
        """Set node parameters live (applied at the next tick); ServiceRefused with the
        node's reasons if any is refused."""
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()
                                                    for name, value in values.items()])
        results = self._call("set_parameters", request, resend=True).results
        refused = [f"{name}: {result.reason}" for name, result in zip(values, results,
                                                                      strict=True)
                   if not result.successful]
        if refused:
            raise ServiceRefused("set_parameters refused " + "; ".join(refused))

    def _clutch_service(self, service: str, clutch: str | None) -> str:
        if clutch is None:
            return service
        if clutch not in self.clutch_names:
            raise ValueError(f"no clutch {clutch!r}: this plant has "
                             f"{', '.join(self.clutch_names) or 'a single clutch'}")
        return f"{clutch}/{service}"

    def _trigger(self, service: str, resend: bool) -> str:
        response = self._call(service, Trigger.Request(), resend)
        if not response.success:
            raise ServiceRefused(f"~/{service} refused: {response.message}")
        return response.message

    def _call(self, service: str, request, resend: bool):
        """The answer of `service`. A request that may be repeated without harm (`resend`)
        is sent again while unanswered, in case the reply was lost (rmw_fastrtps drops the
        reply of a client the node has not matched yet)."""
        link, deadline = self._link, time.monotonic() + self.timeout_s
        keys = []
        while True:
            keys.append((service, link.request(service, request)))
            remaining_s = deadline - time.monotonic()
            try:
                self._receiver.wait_until(
                    lambda: any(key in link.responses for key in keys),
                    min(remaining_s, RESEND_AFTER_S) if resend else remaining_s,
                    f"the answer of ~/{service}", (service,))
                break
            except TimeoutError:
                if not resend or time.monotonic() >= deadline:
                    raise TimeoutError(f"timed out after {self.timeout_s:g} s waiting for "
                                       f"the answer of ~/{service}") from None
        answered = next(key for key in keys if key in link.responses)
        return link.responses.pop(answered)

    # Stopping -------------------------------------------------------------------------------
    def stop(self) -> int | None:
        """Stop the controller, then the node (SIGINT: it closes its bag), each killed if it
        has not exited within stop_timeout_s; returns the node's exit code. Idempotent."""
        if self._stopped:
            return self.node_exit_code
        self._stopped = True
        if self.controller is not None:
            self.controller_exit_code = self.controller.stop(self.stop_timeout_s)
        if self.node is not None:
            self.node_exit_code = self.node.stop(self.stop_timeout_s)
        if self._receiver is not None:
            self._receiver.close()
        if self._link is not None:
            self._link.close()
        if self._lease is not None:
            self._lease.release()
        if self._own_log_dir:
            shutil.rmtree(self.log_dir, ignore_errors=True)
        return self.node_exit_code

    def __enter__(self) -> "SimulatedPlant":
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()


def describe(predicate) -> str:
    """A predicate as an error message names it: a lambda by its source line."""
    name = getattr(predicate, "__name__", "")
    if name != "<lambda>":
        return name or repr(predicate)
    try:
        return "`" + inspect.getsource(predicate).strip() + "`"
    except (OSError, TypeError):
        return "a lambda"
