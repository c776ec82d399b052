"""`clutch-sim review`: the summary of a recorded run, as text or JSON, and its figure."""

import argparse
import json

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.review import review

HELP = "summarise a recorded run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    parser.add_argument("--plot", metavar="OUT.png", help="write the review figure")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--compare", metavar="OTHER_DIR", help="a second run to set beside")


def run(args: argparse.Namespace) -> int:
    recorded = load_run(args.bag)
    result = review(recorded)
    other = None
    if args.compare:
        other_run = load_run(args.compare)
        other = (other_run, review(other_run))
    if args.json:
        document = result.to_dict()
        if other:
            document = {"run": document, "compare": other[1].to_dict()}
        print(json.dumps(document, indent=2))
    else:
        print(result.format(args.bag))
        if other:
            print()
            print(other[1].format(args.compare))
    if args.plot:
        from clutch_sim.analysis.review_plot import write_run_plot  # matplotlib: 0.6 s

        path = write_run_plot(args.plot, str(args.bag), recorded, result,
                              (args.compare, other[0]) if other else None)
        if not args.json:
            print(f"plot                {path}")
    return 0
