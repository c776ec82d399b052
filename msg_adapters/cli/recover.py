"""`clutch-sim recover`: rebuild a complete bag from what a killed recording left on disk."""

import argparse

from clutch_sim.bag import recover

HELP = "rebuild a complete bag from what a killed recording left on disk"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR")


def run(args: argparse.Namespace) -> int:
    print(recover(args.bag).describe())
    return 0
