"""`clutch-sim sweep-rerun`: one run of a sweep again, recorded: the same messages as the
run's kept bag."""

import argparse
from pathlib import Path

from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.sweep.runner import run_one
from clutch_sim.sweep.sampling import run_count
from clutch_sim.sweep.spec import load_spec
from clutch_sim.sweep.table import SPEC_FILE, cell
from msg_adapters.cli.simulate import start_recorder

HELP = "reproduce one run of a sweep, recorded as a bag"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", metavar="DIR", help="the sweep's directory (its spec.yaml)")
    parser.add_argument("--index", type=int, required=True, help="the run's index")
    parser.add_argument("--record", required=True, metavar="BAG", help="the bag to write")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing bag directory given to --record")


def run(args: argparse.Namespace) -> int:
    spec = load_spec(Path(args.dir) / SPEC_FILE)
    if not 0 <= args.index < run_count(spec):
        raise ConfigFileError(f"--index {args.index}: the sweep's runs are 0 to "
                              f"{run_count(spec) - 1}")

    def recorder(_bag_path, run_params, scenario, closed):
        return start_recorder(args, run_params, scenario, closed=closed)

    result = run_one(spec, args.index, args.record, start_recorder=recorder)
    for name, value in {**result.values, **result.metrics}.items():
        print(f"{name:<35} {cell(value) or '-'}")  # as results.csv has it
    print(f"failure                             {result.failure or 'none'}")
    print(f"bag                                 {args.record}")
    return 0
