"""Start-up shared by the project's ROS programs (the node, the example controller): a bad
start is one line and exit code 2, never a traceback, and SIGINT and SIGTERM become a stop
request the program's loop checks."""

import itertools
import os
import signal
import sys

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)

EXIT_BAD_START = 2


def missing_params_file(argv: list[str]) -> str:
    """What is wrong with the first --params-file that cannot be read ('' if none)."""
    for option, path in itertools.pairwise(argv):
        if option == "--params-file" and not os.access(path, os.R_OK):
            reason = "does not exist" if not os.path.exists(path) else "cannot be read"
            return f"parameters file '{path}' {reason}"
    return ""


def start_ros(program: str, argv: list[str]) -> list[str] | None:
    """rclpy initialised with `argv`; the list SIGINT and SIGTERM append to (a stop
    request), or None once the reason it cannot start is printed."""
    problem = missing_params_file(argv)
    if problem:
        print(f"{program}: {problem}", file=sys.stderr)
        return None
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as error:  # e.g. a parameters file that is not valid YAML
        print(f"{program}: cannot start: {str(error).split(', at ')[0]}", file=sys.stderr)
        return None
    stop: list[str] = []
    signal.signal(signal.SIGINT, lambda *_: stop.append("SIGINT"))
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    return stop


def create_node(program: str, make_node, refusals: tuple[type[Exception], ...]):
    """`make_node()`, or None (rclpy shut down) once the refusal of its parameters is
    printed."""
    try:
        return make_node()
    except refusals as error:
        print(f"{program}: invalid parameters: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def shut_down(executor, node) -> None:
    """The end of every program: the executor, the node, rclpy."""
    executor.shutdown(timeout_sec=0.5)
    node.destroy_node()
    rclpy.try_shutdown()
