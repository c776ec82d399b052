"""`clutch-sim replay`: play a recorded bag back onto its topics, like `ros2 bag play`."""

import argparse
import math
import sys

HELP = "play a recorded bag back onto its topics with the recorded timing"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="DIR", help="rosbag2 bag directory")
    parser.add_argument("--rate", type=float, default=1.0, metavar="FACTOR",
                        help="playback speed factor (default: 1.0, the recorded speed)")
    parser.add_argument("--loop", action="store_true",
                        help="play over and over until stopped (Ctrl-C)")
    parser.add_argument("--topics", nargs="+", metavar="T",
                        help="replay only these topics (default: all)")
    parser.add_argument("--clock", action="store_true",
                        help="publish /clock from the bag's log time (100 Hz and at every "
                             "message)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                        help="skip the first SECONDS of the bag (default: 0)")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.5, metavar="SECONDS",
                        help="before playing, wait up to SECONDS for every topic to have a "
                             "subscriber (default: 0.5)")


def _option_error(message: str) -> int:
    print(f"clutch-sim replay: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.rate) and args.rate > 0):
        return _option_error(f"--rate must be a number greater than 0, not {args.rate:g}")
    if not (math.isfinite(args.start_offset) and args.start_offset >= 0):
        return _option_error(f"--start-offset must be 0 s or more, not {args.start_offset:g}")
    if not (math.isfinite(args.wait_for_subscribers) and args.wait_for_subscribers >= 0):
        return _option_error("--wait-for-subscribers must be 0 s or more, not "
                             f"{args.wait_for_subscribers:g}")
    from msg_adapters.bag_player import play_bag

    return play_bag(args.bag, rate=args.rate, loop=args.loop, topics=args.topics,
                    clock=args.clock, start_offset_s=args.start_offset,
                    wait_for_subscribers_s=args.wait_for_subscribers, quiet=args.quiet)
