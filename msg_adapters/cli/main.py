"""`clutch-sim`: the command-line front end. Each subcommand is a module of this package
with its HELP, its add_arguments(parser) and its run(args); a module imports ROS only
inside run, so the subcommands that need no ROS never load it."""

import argparse
import sys

import msg_adapters.ros_env  # noqa: F401  (before anything loads ROS)
from clutch_sim.bag import BagError
from clutch_sim.config.parameters import ParameterError
from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.scenario import ScenarioError
from msg_adapters.cli import demo, drive, recover, replay, resimulate, review, simulate

SUBCOMMANDS = {"simulate": simulate, "replay": replay, "resimulate": resimulate,
               "review": review, "drive": drive, "demo": demo, "recover": recover}

# Errors that are the user's input, reported as one line without a traceback.
USER_ERRORS = (ConfigFileError, ParameterError, ScenarioError, PlantStop, BagError,
               OSError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="clutch-sim",
                                     description="the cone clutch plant's tools")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in SUBCOMMANDS.items():
        subcommand = commands.add_parser(name, help=module.HELP)
        module.add_arguments(subcommand)
        subcommand.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except USER_ERRORS as error:
        print(f"clutch-sim {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
