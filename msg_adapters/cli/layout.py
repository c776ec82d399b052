"""`clutch-sim layout`: the Foxglove and PlotJuggler layouts of a parameters file's topics."""

import argparse
import sys
from pathlib import Path

from clutch_sim.config.params_file import load_params
from clutch_sim.run.viewer_layouts import (
    DEFAULT_NAMESPACE,
    DEFAULT_NODE,
    foxglove_text,
    plotjuggler_text,
)

HELP = "write Foxglove and PlotJuggler layouts for the topics of a parameters file"


def absolute_namespace(text: str) -> str:
    if not text.startswith("/"):
        raise argparse.ArgumentTypeError(f"'{text}' is not absolute: start it with /")
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", help="ROS 2 parameters file (default: built-in defaults)")
    parser.add_argument("--foxglove", metavar="OUT.json",
                        help="write the Foxglove layout (replaced if it exists)")
    parser.add_argument("--plotjuggler", metavar="OUT.xml",
                        help="write the PlotJuggler layout (replaced if it exists)")
    parser.add_argument("--namespace", type=absolute_namespace, default=DEFAULT_NAMESPACE,
                        help=f"the node's namespace (default {DEFAULT_NAMESPACE})")
    parser.add_argument("--node", default=DEFAULT_NODE,
                        help=f"the node's name, for its diagnostics (default {DEFAULT_NODE})")


def run(args: argparse.Namespace) -> int:
    if not (args.foxglove or args.plotjuggler):
        print("clutch-sim layout: error: nothing to write: give --foxglove OUT.json, "
              "--plotjuggler OUT.xml or both", file=sys.stderr)
        return 2
    params = load_params(args.params)  # a bad file: refused before anything is written
    for path, text in ((args.foxglove, foxglove_text), (args.plotjuggler, plotjuggler_text)):
        if path:
            Path(path).write_text(text(params, args.namespace, args.node), encoding="utf-8")
            print(f"layout              {path}")
    return 0
