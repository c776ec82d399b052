"""`clutch-sim`: the command-line front end. Each subcommand lives in its own module;
ROS is only imported by the subcommands that talk to ROS."""

import argparse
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
    simulate.set_defaults(run=_run_simulate)
    return parser


def _run_simulate(args: argparse.Namespace) -> int:
    from msg_adapters.simulate_command import simulate

    return simulate(args)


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
