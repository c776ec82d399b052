"""`clutch-sim review`: the summary of a recorded run, as text or JSON, and its figure."""

import argparse
import json
from pathlib import Path

from clutch_sim.analysis.recorded_run import RecordedRun, load_run
from clutch_sim.analysis.review import Review, review
from msg_adapters.cli.plot_argument import check_plot_argument
from msg_adapters.cli.progress import ProgressBar

HELP = "summarise a recorded run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR", help="bag directory (clutch_sim's, or a "
                                                   "'ros2 bag record' of its topics)")
    parser.add_argument("--plot", metavar="OUT.png", help="write the review figure")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--compare", metavar="OTHER_DIR", help="a second run to set beside")


def run(args: argparse.Namespace) -> int:
    check_plot_argument(args.plot)  # before the bags are read
    recorded = load_run(args.bag)
    other_run = load_run(args.compare) if args.compare else None
    result = _reviewed(recorded, args)
    other = _reviewed(other_run, args) if other_run else None
    if args.json:
        document = result.to_dict()
        if other:
            document = {"run": document, "compare": other.to_dict()}
        print(json.dumps(document, indent=2))
    else:
        print(result.format(args.bag))
        if other:
            print()
            print(other.format(args.compare))
    if args.plot:
        from clutch_sim.analysis.review_plot import write_run_plot

        runs = [result.figure] + ([other.figure] if other else [])
        path = write_run_plot(args.plot, runs, Path(args.bag).name)
        if not args.json:
            print(f"plot                {path}")
    return 0


def _reviewed(recorded: RecordedRun, args: argparse.Namespace) -> Review:
    """One streamed pass over the bag, with a progress bar over its simulated time."""
    start_s, end_s = recorded.span_s
    with ProgressBar(end_s - start_s, unit="s", description=f"review {recorded.bag_dir.name}",
                     quiet=args.quiet) as bar:
        return review(recorded, figure=bool(args.plot),
                      progress=lambda time_s: bar.advance_to(time_s - start_s))
