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
    resim = commands.add_parser(
        "resimulate", help="re-run a recording's inputs through a fresh plant and compare")
    resim.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    resim.add_argument("--tolerance", type=float, default=0.0,
                       help="largest allowed deviation of any signal (default 0: exact)")
    resim.add_argument("--params", help="parameters file whose values replace the recorded")
    resim.add_argument("--record", metavar="OUT", help="record the re-simulated run here")
    resim.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    resim.set_defaults(run=_run_resimulate)
    review = commands.add_parser("review", help="summarise a recorded run")
    review.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    review.add_argument("--plot", metavar="OUT.png", help="write the review figure")
    review.add_argument("--json", action="store_true", help="print the summary as JSON")
    review.add_argument("--compare", metavar="OTHER_DIR", help="a second run to set beside")
    review.set_defaults(run=_run_review)
    recover = commands.add_parser(
        "recover", help="rebuild a complete bag from what a killed recording left on disk")
    recover.add_argument("bag", metavar="DIR")
    recover.set_defaults(run=_run_recover)
    return parser


def _run_simulate(args: argparse.Namespace) -> int:
    from msg_adapters.simulate_command import simulate

    return simulate(args)


def _run_resimulate(args: argparse.Namespace) -> int:
    from msg_adapters.resimulate_command import resimulate_command

    return resimulate_command(args)


def _run_review(args: argparse.Namespace) -> int:
    from msg_adapters.review_command import review_command

    return review_command(args)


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
