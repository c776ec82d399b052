"""Start-up shared by the project's ROS programs (the node, the example controller): -h and
--help print the usage, a bad start is one line and exit code 2, never a traceback, and
SIGINT and SIGTERM become a stop request the program's loop checks."""

import itertools
import os
import shlex
import signal
import sys

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)

EXIT_BAD_START = 2
HELP_OPTIONS = ("-h", "--help")
# rcl's options: before --ros-args rcl leaves them to the program, which would ignore them.
ROS_OPTIONS = frozenset({
    "-p", "--param", "-r", "--remap", "--params-file", "-e", "--enclave", "--log-level",
    "--log-config-file", "--log-file-name", "--enable-rosout-logs", "--disable-rosout-logs",
    "--enable-stdout-logs", "--disable-stdout-logs", "--enable-external-lib-logs",
    "--disable-external-lib-logs"})


def answer_own_arguments(program: str, usage: str, argv: list[str]) -> int | None:
    """The exit code once the program's own arguments, those before --ros-args (`argv[0]`
    aside; ROS's come after it), are answered: 0 after printing `usage` (-h, --help),
    EXIT_BAD_START after refusing one; None when there are none to answer."""
    before, after = _split_at_ros_args(argv[1:])
    # name:=value there is a remapping rcl still reads (deprecated), or a -p or -r value.
    own = [argument for argument in before if ":=" not in argument]
    if any(argument in HELP_OPTIONS for argument in own):
        # One write: a reader that stops early (`--help | head`) finds no second one to break.
        sys.stdout.write(f"{usage}\n")
        return 0
    if not own:
        return None
    misplaced = next((argument for argument in own if argument in ROS_OPTIONS), "")
    if misplaced:  # the command line that would do: all of them after --ros-args
        problem = (f"'{misplaced}' is a ROS argument, read only after --ros-args: "
                   f"{shlex.join([program, '--ros-args', *before, *after])}")
    else:
        problem = f"unrecognized argument '{own[0]}' {_arguments_hint(program)}"
    print(f"{program}: {problem}", file=sys.stderr)
    return EXIT_BAD_START


def _split_at_ros_args(arguments: list[str]) -> tuple[list[str], list[str]]:
    """The arguments before the first --ros-args, and those after it."""
    if "--ros-args" not in arguments:
        return arguments, []
    index = arguments.index("--ros-args")
    return arguments[:index], arguments[index + 1:]


def _arguments_hint(program: str) -> str:
    """Where each kind of argument goes, and where the usage is."""
    return f"(-h and --help go before --ros-args, ROS's after it; see '{program} --help')"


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
    except _rclpy.UnknownROSArgsError as error:  # its text is the list of them
        print(f"{program}: not ROS arguments after --ros-args: {error} "
              f"{_arguments_hint(program)}", file=sys.stderr)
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
