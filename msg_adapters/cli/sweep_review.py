"""`clutch-sim sweep-review`: the spread of each metric of a sweep, as text or JSON, and the
figure of every metric against every varied parameter."""

import argparse
import json
from pathlib import Path

from clutch_sim.sweep.review import review_sweep
from msg_adapters.cli.plot_argument import check_plot_argument

HELP = "summarise a sweep's table of results"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sweep", metavar="DIR", help="a sweep's --out directory")
    parser.add_argument("--plot", metavar="OUT.png",
                        help="write the figure of each metric against each varied parameter")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    check_plot_argument(args.plot)  # before the table is read
    result = review_sweep(args.sweep)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.format(args.sweep))
    if args.plot:
        from clutch_sim.sweep.review_plot import write_sweep_plot

        path = write_sweep_plot(args.plot, result.table, Path(args.sweep).name)
        if not args.json:
            print(f"plot  {path}")
    return 0
