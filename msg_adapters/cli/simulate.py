"""`clutch-sim simulate`: a headless scenario run with CSV output, a bag and a summary."""

import argparse

from clutch_sim.analysis.summary import DrivelineSummaryBuilder, SummaryBuilder
from clutch_sim.config.params_file import load_params
from clutch_sim.run.csv_output import CsvSink, write_parameters_beside
from clutch_sim.run.headless import run_scenario, scenario_params, settle_heap
from clutch_sim.run.scenario import load_scenario

SIMULATE_NAMESPACE = "/clutch"  # the shipped launch file's, so a replay reaches its topics
NODE_NAME = "clutch_sim"
HELP = "run a scenario headless, as fast as possible in simulated time"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", help="ROS 2 parameters file (default: built-in defaults)")
    parser.add_argument("--scenario", required=True, help="scenario YAML file")
    parser.add_argument("--csv", help="write one row per publish period to this CSV file")
    parser.add_argument("--record", metavar="DIR", help="record the run as a rosbag2 bag")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing bag directory given to --record")


def run(args: argparse.Namespace) -> int:
    params = load_params(args.params)
    scenario = load_scenario(args.scenario)
    run_params = scenario_params(params, scenario)  # a bad scenario: refused before any file
    driveline = run_params.driveline
    summary = SummaryBuilder() if driveline is None else DrivelineSummaryBuilder(driveline)
    observers = [lambda tick: summary.add(tick.sample)]
    csv_sink = CsvSink(args.csv, run_params) if args.csv else None
    if csv_sink:
        observers.append(csv_sink)
    recorder = None
    if args.record:
        recorder = start_recorder(args, run_params, scenario)
        observers.append(recorder.headless_observer())
    settle_heap()
    try:
        run_scenario(params, scenario, *observers)
    except BaseException:
        if csv_sink:
            csv_sink.abandon()
            print(f"clutch-sim simulate: run stopped at t = {summary.duration_s:.4f} s; "
                  f"rows so far kept in {csv_sink.partial_path}")
        if recorder:
            recorder.close()
            print(f"clutch-sim simulate: the bag {recorder.bag_dir} holds the run up to there")
        raise
    if csv_sink:
        csv_sink.finish()
    print(summary.format())
    if csv_sink:
        print(f"csv                 {csv_sink.path}")
        if driveline is not None:
            print(f"parameters          {write_parameters_beside(csv_sink.path, run_params)}")
    if recorder:
        recorder.close()
        if recorder.error:
            print(f"clutch-sim simulate: error: {recorder.error}")
            return 1
        print(f"bag                 {recorder.bag_dir}")
    return 0


def start_recorder(args, params, scenario):
    from clutch_sim.run.recording_names import run_topic_names
    from msg_adapters.recorder import Recorder

    return Recorder(args.record, overwrite=args.overwrite,
                    topic_names=run_topic_names(SIMULATE_NAMESPACE, NODE_NAME, params),
                    params=params,
                    run_info={"source": "simulate", "mode": "lockstep",
                              "namespace": SIMULATE_NAMESPACE, "node": NODE_NAME,
                              "command_timeout": "off"},
                    scenario_document=scenario.document)
