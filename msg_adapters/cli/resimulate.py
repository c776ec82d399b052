"""`clutch-sim resimulate`: re-run a recording's inputs through a fresh plant."""

import argparse

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import RecordedCommandLinks, resimulate
from clutch_sim.config.params_file import parameter_values, read_yaml
from msg_adapters.cli.interrupt import StopBetweenTicks
from msg_adapters.cli.progress import ProgressBar

HELP = "re-run a recording's inputs through a fresh plant and compare"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR", help="bag directory recorded by clutch_sim")
    parser.add_argument("--tolerance", type=float, default=0.0,
                        help="largest allowed deviation of any signal (default 0: exact)")
    parser.add_argument("--params", help="parameters file whose values replace the recorded")
    parser.add_argument("--record", metavar="OUT", help="record the re-simulated run here")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing OUT")


def run(args: argparse.Namespace) -> int:
    recorded = load_run(args.bag, need_parameters="resimulate")
    params = recorded.params
    if args.params:
        params = params.replace(parameter_values(read_yaml(args.params, "parameters file"),
                                                 args.params))
    observers, recorder, command_links = [], None, RecordedCommandLinks()
    if args.record:
        recorder = _start_recorder(args, recorded, params)
        observers.append(recorder.headless_observer(command_links))  # as recorded
    start_s, end_s = recorded.span_s
    try:
        with ProgressBar(end_s - start_s, unit="s", quiet=args.quiet,
                         description=f"resimulate {recorded.bag_dir.name}") as bar, \
                StopBetweenTicks() as interrupt:
            comparison = resimulate(recorded, params, *observers, interrupt.observe,
                                    progress=lambda time_s: bar.advance_to(time_s - start_s),
                                    command_links=command_links)
    except KeyboardInterrupt:
        if recorder:  # closed below, before the line is printed
            raise KeyboardInterrupt(f"the bag {recorder.bag_dir} holds the re-simulated run "
                                    "up to there") from None
        raise
    finally:
        if recorder:
            recorder.close()
    print(f"re-simulated {comparison.ticks} ticks of {args.bag} "
          f"({'changed' if args.params else 'recorded'} parameters)")
    print(comparison.format())
    if recorder:
        print(f"bag                 {recorder.bag_dir}")
    if comparison.largest > args.tolerance:
        print(f"largest deviation {comparison.largest:.6g} is above the tolerance "
              f"{args.tolerance:g}")
        return 1
    exact = " (bit-identical)" if comparison.largest == 0.0 else ""
    print(f"all signals within the tolerance {args.tolerance:g}{exact}")
    return 0


def _start_recorder(args, recorded, params):
    from clutch_sim.run.recording_names import RUN_TIME_OFFSET_NS
    from msg_adapters.recorder import Recorder

    info = {**recorded.info, "source": "resimulate", "resimulated_from": str(recorded.bag_dir)}
    for written_by_the_recorder in ("started_at", RUN_TIME_OFFSET_NS):
        info.pop(written_by_the_recorder, None)
    # On the recorded timeline, so the two bags line up.
    return Recorder(args.record, overwrite=args.overwrite,
                    topic_names=recorded.topic_names_for(params),
                    params=params, run_info=info, scenario_document=recorded.scenario_document,
                    time_offset_ns=recorded.time_offset_ns)
