"""The node and the example controller start as a user expects: -h and --help print the
usage and exit, arguments they would ignore and a recording that cannot start are refused
in one line with exit code 2. Real processes, each with a hard timeout and its own ROS
domain id: a program that ignored its arguments would run on until the timeout."""

import re
import signal
import subprocess
import sys
import time

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from msg_adapters.messages.state_messages import state_types
from support import CONFIG, ROOT, NodeProcess, child_env, unique_domain_id

PROGRAMS = {"clutch_sim_node": "msg_adapters.node",
            "clutch-sim-controller": "msg_adapters.engagement_controller"}
# What a ROS user needs from each usage text besides the topics.
USAGE_MUST_NAME = {
    "clutch_sim_node": ["--ros-args --params-file config/cone_clutch.yaml",
                        "generated from the schema", "-r __ns:=/clutch", "-p sim.mode:=lockstep",
                        "ros2 run clutch_sim clutch_sim_node", "~/step", "~/reset"],
    "clutch-sim-controller": ["-r __ns:=/clutch", "ros2 run clutch_sim clutch-sim-controller",
                              "-p actuator:=hydraulic", "joint_states", "normal_force",
                              "~/engage", "~/release"],
}
START_TIMEOUT_S = 60.0  # hard: a loaded machine takes seconds to import rclpy
RECORD = ["-p", "sim.mode:=lockstep", "-p", "record.enabled:=true"]
PARAMS = str(CONFIG / "cone_clutch.yaml")


def run(program: str, *arguments: str, prefix: tuple[str, ...] = ()):
    """`program ARGUMENTS` to its end, on a domain of its own, killed at the timeout."""
    return subprocess.run([*prefix, sys.executable, "-m", PROGRAMS[program], *arguments],
                          cwd=ROOT, capture_output=True, text=True, timeout=START_TIMEOUT_S,
                          env=child_env(unique_domain_id()), check=False)


def refusal(done: subprocess.CompletedProcess, program: str) -> str:
    """The one line of a refused start (exit code 2, no traceback)."""
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith(f"{program}: ")]
    assert len(lines) == 1, done.stderr
    return lines[0]


# Usage -------------------------------------------------------------------------------------
@pytest.mark.parametrize("program", PROGRAMS)
@pytest.mark.parametrize("arguments", [["--help"], ["-h"],
                                       ["--help", "--ros-args", "-r", "__ns:=/clutch"]])
def test_help_prints_the_usage_and_exits_without_starting_ros(program, arguments):
    done = run(program, *arguments)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # no node: rclpy and DDS would log here
    assert done.stdout.startswith(f"usage: {program} [-h] [--ros-args ROS_ARGUMENTS ...]\n")
    for text in USAGE_MUST_NAME[program]:
        assert text in " ".join(done.stdout.split()), text


def test_the_node_usage_names_every_topic_of_the_default_plant():
    usage = run("clutch_sim_node", "--help").stdout
    defaults = validate({})
    topics = [*command_defaults(defaults), JOINT_COMMANDS_TOPIC, *state_types(defaults),
              "/diagnostics", "/clock"]
    named = set(re.findall(r"[\w/~]+", usage))
    assert [topic for topic in topics if topic not in named] == []


# Arguments in the wrong place --------------------------------------------------------------
@pytest.mark.parametrize("program, arguments, spelling", [
    ("clutch_sim_node", ["--params-file", PARAMS],
     f"clutch_sim_node --ros-args --params-file {PARAMS}"),
    ("clutch_sim_node", ["-p", "sim.mode:=lockstep", "--ros-args", "-r", "__ns:=/clutch"],
     "clutch_sim_node --ros-args -p sim.mode:=lockstep -r __ns:=/clutch"),
    ("clutch-sim-controller", ["-p", "actuator:=hydraulic"],
     "clutch-sim-controller --ros-args -p actuator:=hydraulic"),
])
def test_ros_arguments_before_ros_args_are_refused_with_the_right_spelling(
        program, arguments, spelling):
    """rcl reads them only after --ros-args: as given, the program would run without them."""
    line = refusal(run(program, *arguments), program)
    assert f"'{arguments[0]}' is a ROS argument" in line
    assert line.endswith(spelling)


@pytest.mark.parametrize("program", PROGRAMS)
def test_an_unknown_argument_is_refused(program):
    line = refusal(run(program, "--verbose"), program)
    assert "unrecognized argument '--verbose'" in line and f"'{program} --help'" in line


@pytest.mark.parametrize("program", PROGRAMS)
def test_help_after_ros_args_is_refused_as_no_ros_argument(program):
    """Everything after --ros-args is ROS's: --help there is an unknown ROS argument (rclpy
    raised it as a traceback), not a request for the usage."""
    line = refusal(run(program, "--ros-args", "-p", "sim.mode:=lockstep", "--help"), program)
    assert "['--help']" in line and "-h and --help go before --ros-args" in line


# Recording ---------------------------------------------------------------------------------
def test_a_node_refuses_to_start_when_its_bag_exists(tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "notes.txt").write_text("an earlier run's")
    line = refusal(run("clutch_sim_node", "--ros-args", *RECORD, "-p", f"record.path:={bag}"),
                   "clutch_sim_node")
    assert line.startswith(f"clutch_sim_node: cannot record: bag directory {bag} ")
    assert "record.overwrite" in line
    assert [p.name for p in bag.iterdir()] == ["notes.txt"]
    assert (bag / "notes.txt").read_text() == "an earlier run's"


@pytest.mark.parametrize(("overrides", "culprit", "why"), [
    (["impairments.names:=[s]", "impairments.s.topic:=joint_state", "impairments.s.bias:=1.0",
      "impairments.s.field:=data"], "parameter 'impairments.s.topic' = 'joint_state'",
     "is no state or command topic of this plant"),
    (["impairments.names:=[s]", "impairments.s.topic:=joint_states",
      "impairments.s.field:=velocity", "impairments.s.joint:=engine", "impairments.s.bias:=1.0"],
     "parameter 'impairments.s.joint' = 'engine'", "base_shaft"),
    (["sim.mode:=triggered", "impairments.names:=[s]", "impairments.s.topic:=joint_states",
      "impairments.s.drop_rate:=0.1"], "parameter 'impairments.s.drop_rate'", "triggered"),
])
def test_a_node_refuses_impairments_it_cannot_apply_by_name(overrides, culprit, why):
    arguments = [argument for override in overrides for argument in ("-p", override)]
    line = refusal(run("clutch_sim_node", "--ros-args", *arguments), "clutch_sim_node")
    assert line.startswith(f"clutch_sim_node: invalid parameters: {culprit}"), line
    assert why in line


def test_a_node_refuses_to_start_when_its_bag_cannot_be_created(tmp_path):
    not_a_directory = tmp_path / "file"
    not_a_directory.write_text("")
    bag = not_a_directory / "bag"
    line = refusal(run("clutch_sim_node", "--ros-args", *RECORD, "-p", f"record.path:={bag}"),
                   "clutch_sim_node")
    assert line.startswith(f"clutch_sim_node: cannot record: cannot create bag directory {bag}")


def test_a_node_refuses_to_start_when_the_disk_refuses_its_bag(tmp_path):
    """A file size limit (util-linux prlimit) the bag's first records exceed, as on a full
    disk: the refusal names the bag, and the half-made bag is removed."""
    bag = tmp_path / "bag"
    line = refusal(run("clutch_sim_node", "--ros-args", *RECORD, "-p", f"record.path:={bag}",
                       prefix=("prlimit", "--fsize=1000", "--")), "clutch_sim_node")
    assert line == f"clutch_sim_node: cannot record: cannot write bag {bag}: File too large"
    assert not bag.exists()


def test_a_node_asked_to_overwrite_its_bag_starts_and_records(tmp_path):
    """The refusal is the missing record.overwrite's: with it, the old bag is replaced."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("an earlier run's\n")
    node = NodeProcess(unique_domain_id(), [*RECORD, "-p", f"record.path:={bag}", "-p",
                                            "record.overwrite:=true"])
    deadline = time.monotonic() + START_TIMEOUT_S
    while not (bag / "bag_0.mcap").exists():  # the new bag, created at start
        assert node.process.poll() is None, node.output()[1]
        assert time.monotonic() < deadline, "the node never created its bag"
        time.sleep(0.1)
    code, _ = node.stop(signal.SIGTERM, timeout_s=10.0)
    assert code == 0, node.output()[1]
    assert "rosbag2_bagfile_information" in (bag / "metadata.yaml").read_text()
