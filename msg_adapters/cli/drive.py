"""`clutch-sim drive`: a stand-in controller that plays a scenario's inputs to a running
node in real time: commands on its topics, events through its services."""

import argparse
import signal
import sys

from clutch_sim.run.commands import COMMAND_NAMES, is_command_name
from clutch_sim.run.scenario import ScenarioError, load_scenario
from msg_adapters.ros_parameters import override_argument

HELP = "play a scenario's inputs to a running node in real time"
PARAMETERS_TIMEOUT_S = 2.0  # for the node's parameter services to answer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help="scenario YAML file")
    parser.add_argument("--namespace", default="/clutch", help="the node's namespace")
    parser.add_argument("--node", default="clutch_sim", help="the node's name (for services)")
    parser.add_argument("--rate", type=float, default=1000.0, help="command rate, Hz")
    parser.add_argument("--wait", type=float, default=20.0,
                        help="seconds to wait for the node to appear")


def run(args: argparse.Namespace) -> int:
    import rclpy

    from msg_adapters.scenario_driver import ScenarioDriver

    scenario = load_scenario(args.scenario)
    for name in scenario.profiles:  # which plant the node runs, its subscriptions will say
        if not is_command_name(name):
            raise ScenarioError(f"{scenario.source}: inputs.{name}: not an input of a clutch "
                                "or driveline (" + ", ".join(COMMAND_NAMES) + ", or "
                                "<clutch>/normal_force, <clutch>/shift_force, <shaft>/torque)")
    rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("clutch_sim_driver")
    stop = []  # the signals that ended the inputs
    try:
        driver = ScenarioDriver(node, args.namespace, args.node, scenario)
        problem = driver.wait_for_node(args.wait)  # Ctrl-C here: KeyboardInterrupt
        if problem:
            print(f"clutch-sim drive: error: {problem} in {args.namespace}", file=sys.stderr)
            return 2
        unset = _initial_state_not_set(node, f"{args.namespace.rstrip('/')}/{args.node}",
                                       scenario.initial_overrides)
        if unset:
            print("clutch-sim drive: the scenario's initial state is the node's to set: "
                  + " ".join(f"-p {override_argument(k, v)}" for k, v in unset.items()))
        # From here on a signal ends the inputs, and the events sent are still answered.
        signal.signal(signal.SIGTERM, lambda *_: stop.append(signal.SIGTERM))
        signal.signal(signal.SIGINT, lambda *_: stop.append(signal.SIGINT))
        seconds = driver.run(args.rate, lambda: not stop)
        print(f"clutch-sim drive: played {args.scenario} ({scenario.duration_s:g} s of "
              f"inputs) in {seconds:.3f} s"
              + (f" (stopped by {stop[0].name})" if stop else ""))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 128 + stop[0] if stop else 0  # a shell's code for a command a signal ended


def _initial_state_not_set(node, node_name: str, overrides: dict[str, object]) -> dict:
    """The scenario's initial-state parameters whose value the node `node_name` does not
    have (all of them if its parameter services do not answer)."""
    import rclpy
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    if not overrides:
        return {}
    client = AsyncParameterClient(node, node_name)
    if not client.wait_for_services(timeout_sec=PARAMETERS_TIMEOUT_S):
        return dict(overrides)
    future = client.get_parameters(list(overrides))
    rclpy.spin_until_future_complete(node, future, timeout_sec=PARAMETERS_TIMEOUT_S)
    if not future.done():
        return dict(overrides)
    values = [parameter_value_to_python(value) for value in future.result().values]
    return {name: wanted for (name, wanted), value in zip(overrides.items(), values, strict=True)
            if value != wanted}
