"""`clutch-sim demo`: the whole loop end to end. A realtime node with the default
configuration, recording; a controller in the loop in a separate process: the example
engagement controller (`clutch-sim-controller`) closing the loop on the measured slip, or the
scenario player driving the inputs open loop; then the review summary and its figure."""

import argparse
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.review import review
from clutch_sim.bag.metadata import METADATA_FILE_NAME
from clutch_sim.config.params_file import ConfigFileError, load_params
from clutch_sim.run.headless import scenario_params
from clutch_sim.run.scenario import load_scenario
from msg_adapters.cli.simulate import params_file
from msg_adapters.package_files import config_file
from msg_adapters.ros_parameters import override_argument

NAMESPACE = "/clutch"
LOCKED_FOR_S = 0.5  # the controller in the loop: how long the demo runs on after the lock
CONTROLLER_TIMEOUT_S = 60.0
DEMO_FOLDER = Path("clutch_sim_demo")  # the default output's folder, in .gitignore
# The shipped drivelines and the scenario each is demonstrated with.
DRIVELINE_SCENARIOS = {"launch": "launch.yaml", "dct": "dct_upshift.yaml",
                       "dct_hydraulic": "dct_hydraulic_upshift.yaml",
                       "chain": "chain_sequence.yaml",
                       "planetary_two_speed": "planetary_two_speed_upshift.yaml",
                       "freewheel_upshift": "freewheel_upshift.yaml",
                       "launch_shuffle": "launch_shuffle.yaml"}


def _stop(node: subprocess.Popen) -> None:
    """SIGINT (the node closes its bag), then a kill if it does not exit in time."""
    if node.poll() is None:
        node.send_signal(signal.SIGINT)
    try:
        node.wait(timeout=20)
    except subprocess.TimeoutExpired:
        node.kill()
        node.wait()


def _default_output() -> Path:
    """DEMO_FOLDER/<date>-<time>, the folder created if need be."""
    DEMO_FOLDER.mkdir(exist_ok=True)
    return DEMO_FOLDER / datetime.now().strftime("%Y_%m_%d-%H_%M_%S")


def _run_node(node_args: list[str], player: str, scenario_path: Path, duration_s: float) -> str:
    """The node in its own process, driven by `player` until the demo's end, then stopped
    (its bag closed); what went wrong ('' if nothing)."""
    node = subprocess.Popen(node_args)
    try:
        if player == "controller":
            return _run_controller(scenario_path, node)
        return _play_scenario(scenario_path, duration_s)
    finally:
        _stop(node)


def _play_scenario(scenario_path: Path, duration_s: float) -> str:
    """The scenario player in its own process; what went wrong ('' if nothing)."""
    print(f"[demo] driving it from {scenario_path} ({duration_s:g} s)")
    try:
        driver = subprocess.run(
            [sys.executable, "-m", "msg_adapters.cli", "drive", "--scenario",
             str(scenario_path), "--namespace", NAMESPACE], timeout=duration_s + 60,
            check=False)
    except subprocess.TimeoutExpired:
        return "the driver did not finish in time"
    return "the driver failed; see above" if driver.returncode else ""


def _run_controller(scenario_path: Path, node: subprocess.Popen) -> str:
    """The example engagement controller in its own process, closing the loop from the
    scenario's initial state, until the clutch has been locked LOCKED_FOR_S; what went
    wrong ('' if nothing)."""
    print(f"[demo] engaging it with clutch-sim-controller from the initial state of "
          f"{scenario_path}")
    controller = subprocess.Popen([sys.executable, "-m", "msg_adapters.engagement_controller",
                                   "--ros-args", "-r", f"__ns:={NAMESPACE}"])
    try:
        return _wait_for_lock({"the node": node, "the controller": controller})
    finally:
        _stop(controller)


def _wait_for_lock(processes: dict[str, subprocess.Popen]) -> str:
    """Until the node has reported the clutch locked for LOCKED_FOR_S of wall time, or
    one of `processes` ended."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Bool

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("clutch_sim_demo", context=context)
    locked_since: list[float] = []

    def on_locked(message: Bool) -> None:
        if not message.data:
            locked_since.clear()
        elif not locked_since:
            locked_since.append(time.monotonic())

    node.create_subscription(Bool, f"{NAMESPACE}/locked", on_locked,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + CONTROLLER_TIMEOUT_S
    try:
        while not locked_since or time.monotonic() - locked_since[0] < LOCKED_FOR_S:
            if time.monotonic() > deadline:
                return f"the clutch did not lock within {CONTROLLER_TIMEOUT_S:g} s"
            ended = [name for name, process in processes.items() if process.poll() is not None]
            if ended:
                return f"{ended[0]} exited before the clutch locked; see above"
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown(timeout_sec=0.5)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    print(f"[demo] locked; stopping {LOCKED_FOR_S:g} s later")
    return ""


HELP = "node + controller in the loop + recording + review, end to end"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="scenario (default: the shipped engagement)")
    parser.add_argument("--params", help="parameters file for the node (default: the one the "
                                         "scenario names, else the defaults)")
    parser.add_argument("--driveline", choices=sorted(DRIVELINE_SCENARIOS),
                        help="a shipped driveline (config/drivelines/) with its scenario, in "
                             "place of --params and the default scenario")
    parser.add_argument("--player", choices=("controller", "scenario"),
                        help="what drives the node: the example engagement controller (the "
                             "default for the single clutch) or the scenario player (the "
                             "default with --scenario or --driveline)")
    parser.add_argument("--output", metavar="DIR",
                        help=f"bag directory, the figure beside it as DIR.png (default: "
                             f"{DEMO_FOLDER}/<date>-<time> in the working directory)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing DIR")


def run(args: argparse.Namespace) -> int:
    default_scenario = "scenarios/engagement.yaml"
    if args.driveline:
        if args.params:
            raise ConfigFileError("demo: --driveline and --params exclude each other")
        args.params = str(config_file(f"drivelines/{args.driveline}.yaml"))
        default_scenario = f"drivelines/scenarios/{DRIVELINE_SCENARIOS[args.driveline]}"
    player = args.player or ("scenario" if args.scenario or args.driveline else "controller")
    if player == "controller" and args.driveline:
        raise ConfigFileError("demo: the example controller engages a single clutch: use "
                              "--player scenario with --driveline")
    scenario_path = Path(args.scenario or config_file(default_scenario))
    scenario = load_scenario(scenario_path)
    args.params = params_file(args.params, scenario, "demo")
    # A scenario the node would refuse (an initial state or inputs beyond the limits of its
    # parameters) is refused here, before the node starts.
    scenario_params(load_params(args.params), scenario)
    bag = Path(args.output) if args.output else _default_output()
    plot = bag.with_name(bag.name + ".png")
    node_args = [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-r",
                 f"__ns:={NAMESPACE}", "-p", "sim.mode:=realtime", "-p", "record.enabled:=true",
                 "-p", f"record.path:={bag}",
                 "-p", override_argument("record.overwrite", args.overwrite)]
    for name, value in scenario.initial_overrides.items():
        node_args += ["-p", override_argument(name, value)]
    if args.params:
        node_args[4:4] = ["--params-file", str(args.params)]
    print(f"[demo] starting the clutch_sim node in {NAMESPACE} (realtime, recording to {bag})")
    try:
        problem = _run_node(node_args, player, scenario_path, scenario.duration_s)
    except KeyboardInterrupt:  # the terminal's SIGINT reached the node too: it closed the bag
        raise KeyboardInterrupt(f"the bag {bag} holds the run up to there"
                                if (bag / METADATA_FILE_NAME).exists()
                                else "nothing was recorded") from None
    if problem:
        print(f"[demo] {problem}", file=sys.stderr)
        return 1
    from clutch_sim.analysis.review_plot import write_run_plot  # matplotlib: 0.6 s

    result = review(load_run(bag), figure=True)
    print(result.format(str(bag)))
    write_run_plot(plot, [result.figure], bag.name)
    print(f"plot                {plot}")
    return 0
