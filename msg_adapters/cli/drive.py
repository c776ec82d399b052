"""`clutch-sim drive`: a stand-in controller that plays a scenario's inputs to a running
node in real time: commands on its topics, events through its services."""

import argparse
import signal
import sys

from clutch_sim.run.commands import COMMAND_NAMES, is_command_name
from clutch_sim.run.scenario import ScenarioError, load_scenario
from msg_adapters.ros_parameters import override_argument

HELP = "play a scenario's inputs to a running node in real time"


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
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    node = rclpy.create_node("clutch_sim_driver")
    try:
        driver = ScenarioDriver(node, args.namespace, args.node, scenario)
        problem = driver.wait_for_node(args.wait)
        if problem:
            print(f"clutch-sim drive: error: {problem} in {args.namespace}", file=sys.stderr)
            return 2
        if scenario.initial_overrides:
            print("clutch-sim drive: the scenario's initial state is the node's to set: "
                  + " ".join(f"-p {override_argument(k, v)}"
                             for k, v in scenario.initial_overrides.items()))
        seconds = driver.run(args.rate, lambda: not stop)
        print(f"clutch-sim drive: played {args.scenario} ({scenario.duration_s:g} s of "
              f"inputs) in {seconds:.3f} s" + (" (stopped)" if stop else ""))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
