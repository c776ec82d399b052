"""`clutch-sim demo`: the whole loop end to end. A realtime node with the default
configuration, recording; a stand-in controller driving it from the default scenario in a
separate process; then the review summary and its figure."""

import argparse
import signal
import subprocess
import sys
from datetime import datetime
from pathlib import Path

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.review import review
from clutch_sim.config.params_file import ConfigFileError, load_params
from clutch_sim.run.headless import scenario_params
from clutch_sim.run.scenario import load_scenario
from msg_adapters.package_files import config_file
from msg_adapters.ros_parameters import override_argument

NAMESPACE = "/clutch"
# The shipped drivelines and the scenario each is demonstrated with.
DRIVELINE_SCENARIOS = {"launch": "launch.yaml", "dct": "dct_upshift.yaml",
                       "chain": "chain_sequence.yaml"}


def _stop(node: subprocess.Popen) -> None:
    """SIGINT (the node closes its bag), then a kill if it does not exit in time."""
    if node.poll() is None:
        node.send_signal(signal.SIGINT)
    try:
        node.wait(timeout=20)
    except subprocess.TimeoutExpired:
        node.kill()
        node.wait()


HELP = "node + stand-in controller + recording + review, end to end"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="scenario (default: the shipped engagement)")
    parser.add_argument("--params", help="parameters file for the node (default: defaults)")
    parser.add_argument("--driveline", choices=sorted(DRIVELINE_SCENARIOS),
                        help="a shipped driveline (config/drivelines/) with its scenario, in "
                             "place of --params and the default scenario")
    parser.add_argument("--output", metavar="DIR",
                        help="bag directory (default: clutch_sim_demo_<date>-<time>)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing DIR")


def run(args: argparse.Namespace) -> int:
    default_scenario = "scenarios/engagement.yaml"
    if args.driveline:
        if args.params:
            raise ConfigFileError("demo: --driveline and --params exclude each other")
        args.params = str(config_file(f"drivelines/{args.driveline}.yaml"))
        default_scenario = f"drivelines/scenarios/{DRIVELINE_SCENARIOS[args.driveline]}"
    scenario_path = Path(args.scenario or config_file(default_scenario))
    scenario = load_scenario(scenario_path)
    # A scenario the node would refuse (an initial state or inputs beyond the limits of its
    # parameters) is refused here, before the node starts.
    scenario_params(load_params(args.params), scenario)
    bag = Path(args.output or datetime.now().strftime("clutch_sim_demo_%Y_%m_%d-%H_%M_%S"))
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
    node = subprocess.Popen(node_args)
    try:
        print(f"[demo] driving it from {scenario_path} ({scenario.duration_s:g} s)")
        driver = subprocess.run(
            [sys.executable, "-m", "msg_adapters.cli", "drive", "--scenario",
             str(scenario_path), "--namespace", NAMESPACE], timeout=scenario.duration_s + 60,
            check=False)
        if driver.returncode != 0:
            print("[demo] the driver failed; see above", file=sys.stderr)
            return 1
    except subprocess.TimeoutExpired:
        print("[demo] the driver did not finish in time", file=sys.stderr)
        return 1
    finally:
        _stop(node)
    from clutch_sim.analysis.review_plot import write_run_plot  # matplotlib: 0.6 s

    recorded = load_run(bag)
    result = review(recorded)
    print(result.format(str(bag)))
    write_run_plot(plot, str(bag), recorded, result)
    print(f"plot                {plot}")
    return 0
