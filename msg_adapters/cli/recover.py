"""`clutch-sim recover`: rebuild a complete bag from what a killed recording left on disk."""

import argparse

from clutch_sim.bag import recover
from msg_adapters.cli.progress import ProgressBar

HELP = "rebuild a complete bag from what a killed recording left on disk"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR")


def run(args: argparse.Namespace) -> int:
    try:
        with ProgressBar(0, unit="B", description="recover", quiet=args.quiet) as bar:
            report = recover(args.bag, progress=bar.advance_to)
    except KeyboardInterrupt:  # recover() replaces the original only with a complete file
        raise KeyboardInterrupt(f"nothing of {args.bag} is lost: run the command again "
                                "to recover it") from None
    print(report.describe())
    return 0
