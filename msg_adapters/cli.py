"""`clutch-sim`: the command-line front end. Each subcommand lives in its own module;
ROS is only imported by the subcommands that talk to ROS."""

import argparse
import importlib
import sys

import msg_adapters.ros_env  # noqa: F401  (before anything loads ROS)
from clutch_sim.bag import BagError
from clutch_sim.parameters import ParameterError
from clutch_sim.params_file import ConfigFileError
from clutch_sim.scenario import ScenarioError
from clutch_sim.tables import TableRangeError

# Errors that are the user's input, reported as one line without a traceback.
USER_ERRORS = (ConfigFileError, ParameterError, ScenarioError, TableRangeError, BagError,
               OSError)


def _command(module: str, function: str):
    """A subcommand runner that imports its module only when that subcommand runs."""
    def run(args: argparse.Namespace) -> int:
        return getattr(importlib.import_module(module), function)(args)
    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="clutch-sim", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate = commands.add_parser(
        "simulate", help="run a scenario headless, as fast as possible in simulated time")
    simulate.add_argument("--params", help="ROS 2 parameters file (default: built-in defaults)")
    simulate.add_argument("--scenario", required=True, help="scenario YAML file")
    simulate.add_argument("--csv", help="write one row per publish period to this CSV file")
    simulate.add_argument("--record", metavar="DIR", help="record the run as a rosbag2 bag")
    simulate.add_argument("--overwrite", action="store_true",
                          help="replace an existing bag directory given to --record")
    simulate.set_defaults(run=_command("msg_adapters.simulate_command", "simulate"))
    replay = commands.add_parser(
        "replay", help="play a recorded bag back onto its topics with the recorded timing")
    replay.add_argument("bag", metavar="DIR", help="rosbag2 bag directory")
    replay.add_argument("--rate", type=float, default=1.0, metavar="FACTOR",
                        help="playback speed factor (default: 1.0, the recorded speed)")
    replay.add_argument("--loop", action="store_true",
                        help="play over and over until stopped (Ctrl-C)")
    replay.add_argument("--topics", nargs="+", metavar="T",
                        help="replay only these topics (default: all)")
    replay.add_argument("--clock", action="store_true",
                        help="publish /clock from the bag's log time (100 Hz and at every "
                             "message)")
    replay.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                        help="skip the first SECONDS of the bag (default: 0)")
    replay.add_argument("--wait-for-subscribers", type=float, default=0.5, metavar="SECONDS",
                        help="before playing, wait up to SECONDS for every topic to have a "
                             "subscriber (default: 0.5)")
    replay.set_defaults(run=_command("msg_adapters.replay", "replay"))
    resim = commands.add_parser(
        "resimulate", help="re-run a recording's inputs through a fresh plant and compare")
    resim.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    resim.add_argument("--tolerance", type=float, default=0.0,
                       help="largest allowed deviation of any signal (default 0: exact)")
    resim.add_argument("--params", help="parameters file whose values replace the recorded")
    resim.add_argument("--record", metavar="OUT", help="record the re-simulated run here")
    resim.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    resim.set_defaults(run=_command("msg_adapters.resimulate_command", "resimulate_command"))
    review = commands.add_parser("review", help="summarise a recorded run")
    review.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    review.add_argument("--plot", metavar="OUT.png", help="write the review figure")
    review.add_argument("--json", action="store_true", help="print the summary as JSON")
    review.add_argument("--compare", metavar="OTHER_DIR", help="a second run to set beside")
    review.set_defaults(run=_command("msg_adapters.review_command", "review_command"))
    drive = commands.add_parser(
        "drive", help="play a scenario's inputs to a running node in real time")
    drive.add_argument("--scenario", required=True, help="scenario YAML file")
    drive.add_argument("--namespace", default="/clutch", help="the node's namespace")
    drive.add_argument("--node", default="clutch_sim", help="the node's name (for services)")
    drive.add_argument("--rate", type=float, default=1000.0, help="command rate, Hz")
    drive.add_argument("--wait", type=float, default=20.0,
                       help="seconds to wait for the node to appear")
    drive.set_defaults(run=_command("msg_adapters.drive", "drive"))
    demo = commands.add_parser(
        "demo", help="node + stand-in controller + recording + review, end to end")
    demo.add_argument("--scenario", help="scenario (default: the shipped engagement)")
    demo.add_argument("--params", help="parameters file for the node (default: defaults)")
    demo.add_argument("--output", metavar="DIR",
                      help="bag directory (default: clutch_sim_demo_<date>-<time>)")
    demo.add_argument("--overwrite", action="store_true", help="replace an existing DIR")
    demo.set_defaults(run=_command("msg_adapters.demo", "demo"))
    recover = commands.add_parser(
        "recover", help="rebuild a complete bag from what a killed recording left on disk")
    recover.add_argument("bag", metavar="DIR")
    recover.set_defaults(run=_run_recover)
    return parser


def _run_recover(args: argparse.Namespace) -> int:
    from clutch_sim.bag import recover

    report = recover(args.bag)
    print(report.describe())
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except USER_ERRORS as error:
        print(f"clutch-sim {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
