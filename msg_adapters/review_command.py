"""`clutch-sim review`: the summary of a recorded run, as text or JSON, and its figure."""

import argparse
import json

from clutch_sim.recorded_run import load_run
from clutch_sim.review import review


def review_command(args: argparse.Namespace) -> int:
    run = load_run(args.bag)
    result = review(run)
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
        from clutch_sim.review_plot import write_review_plot

        overlay = (args.compare, other[0].samples()) if other else None
        path = write_review_plot(args.plot, str(args.bag), run.samples(), result.summary, overlay)
        if not args.json:
            print(f"plot                {path}")
    return 0
