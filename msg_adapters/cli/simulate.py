"""`clutch-sim simulate`: a headless scenario run with CSV output, a bag and a summary."""

import argparse
import itertools
import sys
from pathlib import Path

import yaml

from clutch_sim.analysis.summary import DrivelineSummaryBuilder, SummaryBuilder
from clutch_sim.config.params_file import load_params
from clutch_sim.run.controller_loop import ControllerError, ControllerInLoop, make_controller
from clutch_sim.run.csv_output import CsvSink, write_parameters_beside
from clutch_sim.run.headless import run_scenario, scenario_params, settle_heap
from clutch_sim.run.impairment_run import CommandImpairments
from clutch_sim.run.scenario import Scenario, load_scenario
from clutch_sim.run.session import Tick, TickObserver
from msg_adapters.cli.interrupt import StopBetweenTicks
from msg_adapters.cli.progress import ProgressBar

SIMULATE_NAMESPACE = "/clutch"  # the shipped launch file's, so a replay reaches its topics
NODE_NAME = "clutch_sim"
HELP = "run a scenario headless, as fast as possible in simulated time"
# Ticks between progress bar updates: 0.5 s of a 1 kHz run, so the bar costs nothing
# measurable of simulate's speed (it redraws at most every 0.25 s of wall time anyway).
PROGRESS_EVERY_TICKS = 500


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", help="ROS 2 parameters file (default: the one the "
                                         "scenario names in 'params:', else built-in defaults)")
    parser.add_argument("--scenario", required=True, help="scenario YAML file")
    parser.add_argument("--csv", help="write one row per publish period to this CSV file")
    parser.add_argument("--record", metavar="DIR", help="record the run as a rosbag2 bag")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing bag directory given to --record")
    parser.add_argument("--controller", metavar="MODULE:FACTORY",
                        help="a controller in the loop (clutch_sim.run.controller_loop): "
                             "FACTORY(params, controller_params) in the importable MODULE")
    parser.add_argument("--controller-param", action="append", default=[], type=_setting,
                        metavar="NAME=VALUE", dest="controller_params",
                        help="one of the controller's controller_params (VALUE read as "
                             "YAML); repeat for more")


def _setting(text: str) -> tuple[str, object]:
    name, equals, value = text.partition("=")
    if not equals or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name, yaml.safe_load(value)


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    params = load_params(params_file(args.params, scenario))
    run_params = scenario_params(params, scenario)  # a bad scenario: refused before any file
    controller = closed_loop(args, params, scenario)
    driveline = run_params.driveline
    summary = SummaryBuilder() if driveline is None else DrivelineSummaryBuilder(driveline)
    observers = [lambda tick: summary.add(tick.sample)]
    csv_sink = CsvSink(args.csv, run_params) if args.csv else None
    if csv_sink:
        observers.append(csv_sink)
    recorder = None
    links = CommandImpairments(run_params)  # the recorder logs the commands they drop
    if args.record:
        recorder = start_recorder(args, run_params, scenario, closed=controller is not None)
        observers.append(recorder.headless_observer(links))
    settle_heap()
    try:
        with ProgressBar(scenario.duration_s, unit="s", quiet=args.quiet,
                         description=f"simulate {Path(args.scenario).name}") as bar, \
                StopBetweenTicks() as interrupt:
            run_scenario(params, scenario, *observers, progress_observer(bar), interrupt.observe,
                         controller=controller, links=links)
    except BaseException as error:
        kept = []
        if csv_sink:
            csv_sink.abandon()
            kept.append(f"run stopped at t = {summary.duration_s:.4f} s; rows so far kept in "
                        f"{csv_sink.partial_path}")
        if recorder:
            recorder.close()
            kept.append(f"the bag {recorder.bag_dir} holds the run up to there")
        if isinstance(error, KeyboardInterrupt):
            raise KeyboardInterrupt("; ".join(kept)) from None  # main says it in one line
        for line in kept:
            print(f"clutch-sim simulate: {line}", file=sys.stderr)
        raise
    if csv_sink:
        csv_sink.finish()
    if recorder:
        recorder.close()  # before any output: a closed pipe must not leave it open
    print(summary.format())
    if csv_sink:
        print(f"csv                 {csv_sink.path}")
        if driveline is not None:
            print(f"parameters          {write_parameters_beside(csv_sink.path, run_params)}")
    if recorder:
        if recorder.error:
            print(f"clutch-sim simulate: error: {recorder.error}")
            return 1
        print(f"bag                 {recorder.bag_dir}")
    return 0


def closed_loop(args: argparse.Namespace, params, scenario: Scenario) -> ControllerInLoop | None:
    """The --controller in the loop, checked against the plant and the scenario (None: the
    scenario's inputs alone)."""
    if args.controller_params and not args.controller:
        raise ControllerError("--controller-param: given without --controller")
    if not args.controller:
        return None
    controller = make_controller(args.controller, params, dict(args.controller_params))
    return ControllerInLoop(controller, args.controller, params, scenario)


def params_file(given: str | None, scenario: Scenario,
                command: str = "simulate") -> str | Path | None:
    """The parameters file to run with: --params if given (saying so on stderr when it
    replaces another one the scenario names), else the scenario's, else None (the
    defaults)."""
    named = scenario.params_path
    if given and named and Path(given).resolve() != Path(named).resolve():
        print(f"clutch-sim {command}: using --params {given}, not {named} "
              f"that {scenario.source} names", file=sys.stderr)
    return given or named


def progress_observer(bar: ProgressBar) -> TickObserver:
    """Moves the bar to each PROGRESS_EVERY_TICKS-th tick's simulated time."""
    ticks = itertools.count()

    def observe(tick: Tick) -> None:
        if next(ticks) % PROGRESS_EVERY_TICKS == 0:
            bar.advance_to(tick.time_s)

    return observe


def start_recorder(args, params, scenario, closed: bool = False):
    """The bag of a headless run: lockstep, or with a controller in the loop triggered (each
    tick's commands applied before its advance, as re-simulation reads it)."""
    from clutch_sim.analysis.recorded_run import recorded_topic_names
    from msg_adapters.recorder import Recorder

    return Recorder(args.record, overwrite=args.overwrite,
                    topic_names=recorded_topic_names(SIMULATE_NAMESPACE, NODE_NAME, params),
                    params=params,
                    run_info={"source": "simulate",
                              "mode": "triggered" if closed else "lockstep",
                              "namespace": SIMULATE_NAMESPACE, "node": NODE_NAME,
                              "command_timeout": "off"},
                    scenario_document=scenario.document)
