"""`clutch-sim simulate`: a headless scenario run with CSV output and a summary."""

import argparse

from clutch_sim.csv_output import CsvSink
from clutch_sim.headless import run_scenario
from clutch_sim.params_file import load_params
from clutch_sim.scenario import load_scenario
from clutch_sim.summary import SummaryBuilder, format_summary


def simulate(args: argparse.Namespace) -> int:
    params = load_params(args.params)
    scenario = load_scenario(args.scenario)
    summary = SummaryBuilder()
    csv_sink = CsvSink(args.csv) if args.csv else None
    observers = [lambda tick: summary.add(tick.sample)] + ([csv_sink] if csv_sink else [])
    try:
        run_scenario(params, scenario, *observers)
    except BaseException:
        if csv_sink:
            csv_sink.abandon()
            print(f"clutch-sim simulate: run stopped at t = {summary.summary.duration_s:.4f} s; "
                  f"rows so far kept in {csv_sink.partial_path}")
        raise
    if csv_sink:
        csv_sink.finish()
    print(format_summary(summary.summary))
    if csv_sink:
        print(f"csv                 {csv_sink.path}")
    return 0
