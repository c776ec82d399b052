"""`clutch-sim resimulate`: re-run a recording's inputs through a fresh plant."""

import argparse

from clutch_sim.params_file import parameter_values, read_yaml
from clutch_sim.recorded_run import load_run
from clutch_sim.resimulate import resimulate


def resimulate_command(args: argparse.Namespace) -> int:
    run = load_run(args.bag)
    params = run.params
    if args.params:
        params = params.replace(parameter_values(read_yaml(args.params, "parameters file"),
                                                 args.params))
    observers, recorder = [], None
    if args.record:
        recorder = _start_recorder(args, run, params)
        observers.append(recorder.headless_observer())
    try:
        comparison = resimulate(run, params, *observers)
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


def _start_recorder(args, run, params):
    from msg_adapters.recorder import Recorder

    info = {**run.info, "source": "resimulate", "resimulated_from": str(run.bag.path)}
    info.pop("started_at", None)
    return Recorder(args.record, overwrite=args.overwrite, topic_names=run.topic_names,
                    params=params, run_info=info, scenario_document=run.scenario_document)
