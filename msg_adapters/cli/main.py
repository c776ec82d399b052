"""`clutch-sim`: the command-line front end. Each subcommand is a module of this package
with its HELP, its add_arguments(parser) and its run(args); a module imports ROS only
inside run, so the subcommands that need no ROS never load it. Every subcommand has
`--quiet` (no progress bar), which its run reads as `args.quiet`.

What the user gets wrong is one line on stderr, `clutch-sim COMMAND: error: ...`, and exit
2. Ctrl-C is one line too, and exit 130: a subcommand that keeps something (rows, a bag)
says what by raising `KeyboardInterrupt("the bag DIR holds the run up to there")`."""

import argparse
import importlib
import os
import sys

import msg_adapters.ros_env  # noqa: F401  (before anything loads ROS)
from clutch_sim.bag import BagError
from clutch_sim.config.parameters import ParameterError
from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.controller_loop import ControllerError
from clutch_sim.run.scenario import ScenarioError
from msg_adapters.cli.progress import add_quiet_argument

# Each the name of its module in this package ('-' for its '_'), imported when it runs (or
# for the overall help): a command loads only what it needs (the others' imports took 0.05 s
# of the 0.5 s review of a 1-minute bag).
SUBCOMMANDS = ("simulate", "replay", "resimulate", "review", "drive", "demo", "recover",
               "layout", "sweep", "sweep-rerun", "sweep-review")

# Errors that are the user's input, reported as one line without a traceback.
USER_ERRORS = (ConfigFileError, ParameterError, ScenarioError, PlantStop, BagError,
               ControllerError, OSError)
INTERRUPTED_EXIT = 130  # 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C


class CliParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line naming the subcommand, with exit 2
    (argparse's own prints the usage first)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser(chosen: str | None = None) -> argparse.ArgumentParser:
    """The parser of the `chosen` subcommand alone, or of all of them."""
    parser = CliParser(prog="clutch-sim", description="the cone clutch plant's tools")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in [chosen] if chosen in SUBCOMMANDS else SUBCOMMANDS:
        module = importlib.import_module(f"msg_adapters.cli.{name.replace('-', '_')}")
        subcommand = commands.add_parser(name, help=module.HELP)
        module.add_arguments(subcommand)
        add_quiet_argument(subcommand)
        subcommand.set_defaults(run=module.run, command_parser=subcommand)
    return parser


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """The parsed command line; an unknown option is reported by its subcommand's parser
    (argparse leaves it to the top level, which would name no subcommand)."""
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((argument for argument in argv if not argument.startswith("-")), None)
    args, unknown = build_parser(chosen).parse_known_args(argv)
    if unknown:
        args.command_parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_arguments(argv)
    try:
        code = args.run(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except BrokenPipeError:  # `clutch-sim ... | head`: silent, as Unix tools are
        _discard_stdout()
        return 2
    except USER_ERRORS as error:
        print(f"clutch-sim {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        # A subcommand says what it kept by raising KeyboardInterrupt("what was kept").
        kept = f"; {interrupt}" if interrupt.args else ""
        print(f"clutch-sim {args.command}: interrupted (Ctrl-C){kept}", file=sys.stderr)
        return INTERRUPTED_EXIT


def _discard_stdout() -> None:
    """Point stdout at /dev/null, so flushing what is still buffered at exit cannot fail
    on the closed pipe again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
