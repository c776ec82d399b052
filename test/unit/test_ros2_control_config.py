"""The shipped ros2_control example (config/ros2_control/) agrees with the node.

ros2_control has no PyPI wheels, so its launch file cannot run here: these checks read the
files and compare every name a Jazzy install would need to match, the way
joint_state_topic_hardware_interface/JointStateTopicSystem uses them: it publishes one
JointState on joint_commands_topic (every joint of the <ros2_control> block in block order,
one effort per joint with an effort command interface and one position per joint with a
position command interface, each in block order) and reads joint_states_topic.

Two sets of files, each checked alike: the effort set (every joint takes an effort: an ideal
actuator's normal force, a hydraulic one's pressure) and the electromechanical set (the
actuator joint takes its travel as a position, the shafts their efforts)."""

import ast
import runpy
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pytest
import setuptools

from clutch_sim.config.params_file import load_params, read_yaml
from clutch_sim.config.schema import PARAMETERS_BY_NAME
from clutch_sim.config.values import ParameterError
from clutch_sim.run.joint_commands import read_joint_commands
from support import CONFIG, ROOT

FOLDER = CONFIG / "ros2_control"
LAUNCH = FOLDER / "clutch_sim_ros2_control.launch.py"
PLUGIN = "joint_state_topic_hardware_interface/JointStateTopicSystem"
FORWARD = "forward_command_controller/ForwardCommandController"
XACRO_NS = "{http://www.ros.org/wiki/xacro}"
# Hardware parameter -> the node's relative topic name (docs/node.md).
NODE_TOPICS = {"joint_commands_topic": "joint_commands", "joint_states_topic": "joint_states"}
JOINT_PARAMETERS = ("joints.base_name", "joints.follower_name", "joints.actuator_name")
COMMAND_INTERFACES = ("effort", "position")  # the order the checks list them in


@dataclass(frozen=True)
class FileSet:
    """One set of shipped files and what its block must say: the command interface of each
    joint (by its joints.* parameter), and the actuator models its node parameters serve
    (the first: the one they set)."""

    key: str  # its key in the launch file's FILE_SETS
    xacro: Path
    controllers: Path
    node_params: Path
    commands: dict[str, str]
    models: tuple[str, ...]

    def files(self) -> tuple[Path, Path, Path]:
        return self.xacro, self.controllers, self.node_params


EFFORT = FileSet("effort", FOLDER / "clutch_sim.ros2_control.xacro", FOLDER / "controllers.yaml",
                 FOLDER / "clutch_sim.yaml",
                 {"joints.base_name": "effort", "joints.follower_name": "effort",
                  "joints.actuator_name": "effort"},
                 ("ideal", "hydraulic"))
ELECTROMECHANICAL = FileSet(
    "electromechanical", FOLDER / "clutch_sim_electromechanical.ros2_control.xacro",
    FOLDER / "controllers_electromechanical.yaml", FOLDER / "clutch_sim_electromechanical.yaml",
    {"joints.base_name": "effort", "joints.follower_name": "effort",
     "joints.actuator_name": "position"},
    ("electromechanical",))
FILE_SETS = (EFFORT, ELECTROMECHANICAL)
# Every (set, actuator model) the shipped files serve.
SERVED = [(files, model) for files in FILE_SETS for model in files.models]


@pytest.fixture(params=FILE_SETS, ids=lambda files: files.key)
def files(request) -> FileSet:
    return request.param


def default(name: str) -> object:
    return PARAMETERS_BY_NAME[name].default


def robot(files: FileSet) -> ET.Element:
    # ElementTree refuses an undeclared `xacro:` prefix, so this also checks the namespace.
    return ET.parse(files.xacro).getroot()


def block(files: FileSet) -> ET.Element:
    blocks = robot(files).findall("ros2_control")
    assert len(blocks) == 1, "expected one <ros2_control> block"
    return blocks[0]


def hardware_params(files: FileSet) -> dict[str, str]:
    return {p.get("name"): p.text.strip()
            for p in block(files).find("hardware").findall("param")}


def block_joints(files: FileSet) -> list[ET.Element]:
    return block(files).findall("joint")


def names(elements: list[ET.Element]) -> list[str]:
    return [element.get("name") for element in elements]


def command_joints(files: FileSet, interface: str) -> list[str]:
    """The joints the plugin sends a value of `interface` for, in the order it sends them."""
    return [joint.get("name") for joint in block_joints(files)
            if interface in names(joint.findall("command_interface"))]


def effort_joints(files: FileSet) -> list[str]:
    return command_joints(files, "effort")


def position_joints(files: FileSet) -> list[str]:
    return command_joints(files, "position")


def node_defaults() -> set[str]:
    return {default(name) for name in JOINT_PARAMETERS}


def node_params(files: FileSet, model: str | None = None):
    """The set's node parameters as the launch file gives them (actuator:=model)."""
    return load_params(files.node_params, None if model is None else {"actuator.model": model})


def xacro_properties(files: FileSet) -> dict[str, float]:
    """The numeric <xacro:property> values, in file order (an expression may use the ones
    before it, and max/min, as xacro evaluates it)."""
    properties: dict[str, float] = {}
    for element in robot(files).iter(f"{XACRO_NS}property"):
        properties[element.get("name")] = xacro_value(element.get("value"), properties)
    return properties


def xacro_value(text: str, properties: dict[str, float]) -> float:
    if text.startswith("${") and text.endswith("}"):
        return float(eval(text[2:-1], {"__builtins__": {}, "max": max, "min": min},
                          dict(properties)))
    return float(text)


def urdf_limits(files: FileSet) -> dict[str, dict[str, float]]:
    """Each URDF joint's <limit> attributes, evaluated."""
    properties = xacro_properties(files)
    return {joint.get("name"): {key: xacro_value(value, properties)
                                for key, value in joint.find("limit").attrib.items()}
            for joint in robot(files).findall("joint")}


def launch_tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), str(LAUNCH))


def launch_strings() -> set[str]:
    return {node.value for node in ast.walk(launch_tree())
            if isinstance(node, ast.Constant) and isinstance(node.value, str)}


def launch_constant(name: str) -> object:
    """A module-level literal of the launch file."""
    for statement in launch_tree().body:
        if (isinstance(statement, ast.Assign)
                and [getattr(t, "id", None) for t in statement.targets] == [name]):
            return ast.literal_eval(statement.value)
    raise AssertionError(f"the launch file has no literal {name}")


def launch_calls(function: str) -> list[ast.Call]:
    return [call for call in ast.walk(launch_tree())
            if isinstance(call, ast.Call) and getattr(call.func, "id", None) == function]


def launch_node(executable: str) -> dict[str, object]:
    """The constant keyword arguments of the launch file's Node(executable=...)."""
    return {k.arg: k.value.value for k in launch_node_call(executable).keywords
            if isinstance(k.value, ast.Constant)}


def launch_node_call(executable: str) -> ast.Call:
    for call in launch_calls("Node"):
        kwargs = {k.arg: k.value.value for k in call.keywords
                  if isinstance(k.value, ast.Constant)}
        if kwargs.get("executable") == executable:
            return call
    raise AssertionError(f"the launch file starts no {executable}")


def node_namespace() -> str:
    return "/" + launch_node("clutch_sim_node")["namespace"].strip("/")


def controllers_document(files: FileSet) -> dict:
    return read_yaml(files.controllers, "controllers")


def controller_types(files: FileSet) -> dict[str, str]:
    manager = controllers_document(files)["controller_manager"]["ros__parameters"]
    return {name: value["type"] for name, value in manager.items() if isinstance(value, dict)}


def test_every_file_parses(files):
    for path in (files.controllers, files.node_params):
        assert isinstance(read_yaml(path, "yaml"), dict), path
    assert robot(files).tag == "robot"
    launch_tree()


def test_the_hardware_is_the_topic_plugin_on_the_node_topics(files):
    assert block(files).get("type") == "system"
    assert block(files).find("hardware/plugin").text.strip() == PLUGIN
    params = hardware_params(files)
    for parameter, topic in NODE_TOPICS.items():
        assert params.get(parameter) == f"{node_namespace()}/{topic}", parameter
    # Summing "wrapped" angles would corrupt the actuator's position in metres.
    assert params.get("sum_wrapped_joint_states", "false") == "false"


def test_the_plugin_publishes_every_cycle(files):
    # Effort joints: with any threshold >= 0 the plugin skips cycles (before 1.1.0, all); a
    # settled travel would hold back the shaft efforts with it.
    assert float(hardware_params(files)["trigger_joint_command_threshold"]) == -1


def test_the_block_is_plain_xml(files):
    # Unevaluated xacro in the block would make the checks here read text xacro replaces.
    for element in block(files).iter():
        assert not element.tag.startswith(XACRO_NS), element.tag
        for text in (element.text or "", *element.attrib.values()):
            assert "${" not in text and "$(" not in text, (element.tag, text)


def test_every_joint_takes_its_one_command_from_zero_and_reports_its_state(files):
    expected = {default(parameter): interface for parameter, interface in files.commands.items()}
    for joint in block_joints(files):
        commands = joint.findall("command_interface")
        # One command per joint: the node reads efforts, and an electromechanical actuator's
        # position, only.
        assert names(commands) == [expected[joint.get("name")]], joint.get("name")
        initial = {p.get("name"): p.text for p in commands[0].findall("param")}
        # Without it the plugin sends NaN until a controller commands; the node rejects NaN.
        assert float(initial["initial_value"]) == 0.0, joint.get("name")
        states = names(joint.findall("state_interface"))
        assert states == ["position", "velocity", "effort"], joint.get("name")


def test_the_joints_are_the_node_joints(files):
    assert set(names(block_joints(files))) == node_defaults()
    assert len(block_joints(files)) == len(node_defaults())
    # Jazzy refuses a <ros2_control> joint that is no joint of the URDF.
    kinds = {joint.get("name"): joint.get("type") for joint in robot(files).findall("joint")}
    for name in JOINT_PARAMETERS[:2]:
        assert kinds[default(name)] == "continuous", name
    assert kinds[default("joints.actuator_name")] == "prismatic"


def test_the_urdf_limits_clip_nothing_the_plant_accepts(files):
    # A controller manager enforcing command limits would clip a command beyond them.
    limits = urdf_limits(files)
    for name in JOINT_PARAMETERS[:2]:
        shaft = limits[default(name)]
        assert shaft["effort"] >= default("limits.max_torque"), name
        assert shaft["velocity"] >= default("limits.max_speed"), name
    actuator = limits[default("joints.actuator_name")]
    assert actuator["velocity"] >= default("limits.max_speed")  # the travel is not ramped
    if files.commands["joints.actuator_name"] == "effort":
        # A force (N), or a hydraulic actuator's pressure (Pa).
        largest = {"ideal": default("limits.max_force"),
                   "hydraulic": default("actuator.hydraulic.max_pressure")}
        assert actuator["effort"] >= max(largest[model] for model in files.models)
    else:
        # The plant takes |travel| up to max_travel: the limits are its.
        travel = default("actuator.electromechanical.max_travel")
        assert (actuator["lower"], actuator["upper"]) == (-travel, travel)
        assert actuator["effort"] >= default("limits.max_force")  # a state: the force


@pytest.mark.parametrize("files, model", SERVED, ids=[f"{f.key}-{m}" for f, m in SERVED])
def test_the_node_parameters_match_the_block(files, model):
    # load_params refuses a name that is no parameter and validates every value.
    params = node_params(files)
    assert params["actuator.model"] == files.models[0]
    params = node_params(files, model)
    assert params["actuator.model"] == model
    assert {params[name] for name in JOINT_PARAMETERS} == set(names(block_joints(files)))
    assert params["joints.effort_command_joints"] == tuple(effort_joints(files))
    assert params["joints.position_command_joints"] == tuple(position_joints(files))
    # The plugin keeps the last state of a joint its message lacks.
    assert params["joints.publish_actuator"] is True
    assert params["sim.mode"] == "realtime"
    # A bare `clutch_sim:` key would not reach the node in its namespace.
    assert set(read_yaml(files.node_params, "yaml")) <= {"/**",
                                                         f"{node_namespace()}/clutch_sim"}


def test_the_controllers_claim_every_command_interface_once(files):
    document = controllers_document(files)
    manager = document["controller_manager"]["ros__parameters"]
    assert manager["update_rate"] == node_params(files)["sim.publish_rate"] == 1000
    types = controller_types(files)
    assert types.pop("joint_state_broadcaster") == "joint_state_broadcaster/JointStateBroadcaster"
    claimed = []
    for name, kind in types.items():
        assert kind == FORWARD, name
        section = document[name]["ros__parameters"]
        assert section["interface_name"] in COMMAND_INTERFACES, name
        claimed += [(joint, section["interface_name"]) for joint in section["joints"]]
    block_interfaces = [(joint, interface) for interface in COMMAND_INTERFACES
                        for joint in command_joints(files, interface)]
    assert sorted(claimed) == sorted(block_interfaces)


@pytest.mark.parametrize("files, model", SERVED, ids=[f"{f.key}-{m}" for f, m in SERVED])
def test_a_message_in_the_plugin_layout_commands_the_joints(files, model):
    # The plugin's message: every joint in block order, then the effort and position
    # command values, each in block order.
    joint_names = names(block_joints(files))
    values = {default("joints.base_name"): 50.0, default("joints.follower_name"): -20.0,
              default("joints.actuator_name"): {"ideal": 1500.0, "hydraulic": 8.0e5,
                                                "electromechanical": 0.004}[model]}
    efforts = [values[name] for name in effort_joints(files)]
    positions = [values[name] for name in position_joints(files)]
    commands = read_joint_commands(node_params(files, model), joint_names, positions, [],
                                   efforts)
    assert commands.refusal == "" and commands.unknown == ()
    assert commands.efforts == tuple((name, values[name]) for name in effort_joints(files))
    assert commands.positions == tuple((name, values[name]) for name in position_joints(files))
    actuator = default("joints.actuator_name")
    where = commands.positions if model == "electromechanical" else commands.efforts
    assert (actuator, values[actuator]) in where


def test_the_electromechanical_actuator_takes_its_travel_and_the_shafts_their_efforts():
    files = ELECTROMECHANICAL
    params = node_params(files)
    joint_names = names(block_joints(files))
    assert joint_names == ["base_shaft", "follower_shaft", "clutch_actuator"]
    commands = read_joint_commands(params, joint_names, [0.004], [], [50.0, -20.0])
    assert commands.refusal == ""
    assert commands.positions == (("clutch_actuator", 0.004),)
    assert commands.efforts == (("base_shaft", 50.0), ("follower_shaft", -20.0))


def test_a_shaft_position_stays_refused():
    params = node_params(ELECTROMECHANICAL)
    joint_names = names(block_joints(ELECTROMECHANICAL))
    # A block giving the base shaft a position too: two positions for one position joint.
    commands = read_joint_commands(params, joint_names, [0.1, 0.004], [], [50.0, -20.0])
    assert commands.refusal and "position" in commands.refusal
    assert commands.efforts == commands.positions == ()
    # Nor can the parameters give a shaft a position command interface.
    with pytest.raises(ParameterError, match="takes no position command"):
        load_params(ELECTROMECHANICAL.node_params, {"joints.position_command_joints":
                                                    ["base_shaft", "clutch_actuator"]})
    # The effort set's node takes no position at all.
    for model in EFFORT.models:
        commands = read_joint_commands(node_params(EFFORT, model), names(block_joints(EFFORT)),
                                       [0.1], [], [50.0, -20.0, 1500.0])
        assert commands.refusal and "position" in commands.refusal, model


def test_the_electromechanical_actuator_takes_one_command():
    # Listed with the efforts too, it is refused: it takes its travel as a position only.
    with pytest.raises(ParameterError, match="'clutch_actuator' takes no effort"):
        load_params(ELECTROMECHANICAL.node_params, {"joints.effort_command_joints":
                                                    ["base_shaft", "follower_shaft",
                                                     "clutch_actuator"]})


def test_the_launch_file_starts_everything_from_the_installed_folder():
    strings = launch_strings()
    files = {s for s in strings if s.endswith((".xacro", ".yaml"))}
    assert files == {path.name for file_set in FILE_SETS for path in file_set.files()}
    assert all((FOLDER / name).is_file() for name in files)
    assert {"clutch_sim", "config", "ros2_control"} <= strings  # share/clutch_sim/config/...
    for file_set in FILE_SETS:
        assert set(controller_types(file_set)) <= strings  # every controller has a spawner
    node = launch_node("clutch_sim_node")
    assert (node["package"], node["name"], node["namespace"]) == ("clutch_sim", "clutch_sim",
                                                                   "clutch")
    # Namespaced, its joint_state_broadcaster would publish on the node's own joint_states.
    assert "namespace" not in launch_node("ros2_control_node")


def test_the_launch_argument_chooses_the_files_of_the_actuator():
    file_sets = launch_constant("FILE_SETS")
    assert set(file_sets) == {file_set.key for file_set in FILE_SETS}
    for file_set in FILE_SETS:
        urdf, controllers, node_parameters, spawned = file_sets[file_set.key]
        assert (urdf, controllers, node_parameters) == tuple(p.name for p in file_set.files())
        # Every controller of its controllers file is spawned, and only those.
        assert sorted(spawned) == sorted(controller_types(file_set)), file_set.key
    actuators = launch_constant("ACTUATORS")
    assert actuators == {model: file_set.key for file_set, model in SERVED}
    # Every actuator model of the node, the existing (effort) set by default.
    assert set(actuators) == set(PARAMETERS_BY_NAME["actuator.model"].choices)
    [argument] = launch_calls("DeclareLaunchArgument")
    assert ast.literal_eval(argument.args[0]) == "actuator"
    keywords = {k.arg: k.value for k in argument.keywords}
    assert ast.literal_eval(keywords["default_value"]) == "ideal" == default("actuator.model")
    assert actuators["ideal"] == EFFORT.key
    assert ast.unparse(keywords["choices"]) == "list(ACTUATORS)"
    # The node's actuator.model is the argument's (after its parameters file).
    parameters = {k.arg: k.value for k in launch_node_call("clutch_sim_node").keywords}
    assert ast.unparse(parameters["parameters"]).endswith("{'actuator.model': actuator}]")


def test_setup_installs_the_folder(monkeypatch):
    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    runpy.run_path("setup.py")
    installed = dict(captured["data_files"])["share/clutch_sim/config/ros2_control"]
    shipped = {f"config/ros2_control/{p.name}" for p in FOLDER.iterdir() if p.is_file()}
    assert sorted(installed) == sorted(shipped)
