"""The shipped ros2_control example (config/ros2_control/) agrees with the node.

ros2_control has no PyPI wheels, so its launch file cannot run here: these checks read the
files and compare every name a Jazzy install would need to match, the way
joint_state_topic_hardware_interface/JointStateTopicSystem uses them: it publishes one
JointState on joint_commands_topic (every joint of the <ros2_control> block in block order,
one effort per joint with an effort command interface) and reads joint_states_topic."""

import ast
import runpy
import xml.etree.ElementTree as ET

import setuptools

from clutch_sim.config.params_file import load_params, read_yaml
from clutch_sim.config.schema import PARAMETERS_BY_NAME
from support import CONFIG, ROOT

FOLDER = CONFIG / "ros2_control"
XACRO = FOLDER / "clutch_sim.ros2_control.xacro"
CONTROLLERS = FOLDER / "controllers.yaml"
NODE_PARAMS = FOLDER / "clutch_sim.yaml"
LAUNCH = FOLDER / "clutch_sim_ros2_control.launch.py"
PLUGIN = "joint_state_topic_hardware_interface/JointStateTopicSystem"
FORWARD = "forward_command_controller/ForwardCommandController"
XACRO_NS = "{http://www.ros.org/wiki/xacro}"
# Hardware parameter -> the node's relative topic name (README, The node).
NODE_TOPICS = {"joint_commands_topic": "joint_commands", "joint_states_topic": "joint_states"}
JOINT_PARAMETERS = ("joints.base_name", "joints.follower_name", "joints.actuator_name")


def robot() -> ET.Element:
    # ElementTree refuses an undeclared `xacro:` prefix, so this also checks the namespace.
    return ET.parse(XACRO).getroot()


def block() -> ET.Element:
    blocks = robot().findall("ros2_control")
    assert len(blocks) == 1, "expected one <ros2_control> block"
    return blocks[0]


def hardware_params() -> dict[str, str]:
    return {p.get("name"): p.text.strip() for p in block().find("hardware").findall("param")}


def block_joints() -> list[ET.Element]:
    return block().findall("joint")


def names(elements: list[ET.Element]) -> list[str]:
    return [element.get("name") for element in elements]


def effort_joints() -> list[str]:
    """The joints the plugin sends an effort for, in the order it sends them."""
    return [joint.get("name") for joint in block_joints()
            if "effort" in names(joint.findall("command_interface"))]


def node_defaults() -> set[str]:
    return {PARAMETERS_BY_NAME[name].default for name in JOINT_PARAMETERS}


def launch_tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), str(LAUNCH))


def launch_strings() -> set[str]:
    return {node.value for node in ast.walk(launch_tree())
            if isinstance(node, ast.Constant) and isinstance(node.value, str)}


def launch_node(executable: str) -> dict[str, object]:
    """The constant keyword arguments of the launch file's Node(executable=...)."""
    for call in ast.walk(launch_tree()):
        if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "Node":
            kwargs = {k.arg: k.value.value for k in call.keywords
                      if isinstance(k.value, ast.Constant)}
            if kwargs.get("executable") == executable:
                return kwargs
    raise AssertionError(f"the launch file starts no {executable}")


def node_namespace() -> str:
    return "/" + launch_node("clutch_sim_node")["namespace"].strip("/")


def controller_types() -> dict[str, str]:
    manager = read_yaml(CONTROLLERS, "controllers")["controller_manager"]["ros__parameters"]
    return {name: value["type"] for name, value in manager.items() if isinstance(value, dict)}


def test_every_file_parses():
    for path in (CONTROLLERS, NODE_PARAMS):
        assert isinstance(read_yaml(path, "yaml"), dict), path
    assert robot().tag == "robot"
    launch_tree()


def test_the_hardware_is_the_topic_plugin_on_the_node_topics():
    assert block().get("type") == "system"
    assert block().find("hardware/plugin").text.strip() == PLUGIN
    params = hardware_params()
    for parameter, topic in NODE_TOPICS.items():
        assert params.get(parameter) == f"{node_namespace()}/{topic}", parameter
    # Summing "wrapped" angles would corrupt the actuator's position in metres.
    assert params.get("sum_wrapped_joint_states", "false") == "false"


def test_the_plugin_publishes_every_cycle():
    # Effort-only joints: with any threshold >= 0 the plugin skips cycles (before 1.1.0, all).
    assert float(hardware_params()["trigger_joint_command_threshold"]) == -1


def test_the_block_is_plain_xml():
    # Unevaluated xacro in the block would make the checks here read text xacro replaces.
    for element in block().iter():
        assert not element.tag.startswith(XACRO_NS), element.tag
        for text in (element.text or "", *element.attrib.values()):
            assert "${" not in text and "$(" not in text, (element.tag, text)


def test_every_joint_takes_an_effort_from_zero_and_reports_its_state():
    for joint in block_joints():
        commands = joint.findall("command_interface")
        assert names(commands) == ["effort"], joint.get("name")  # the node reads efforts only
        initial = {p.get("name"): p.text for p in commands[0].findall("param")}
        # Without it the plugin sends NaN until a controller commands; the node rejects NaN.
        assert float(initial["initial_value"]) == 0.0, joint.get("name")
        states = names(joint.findall("state_interface"))
        assert states == ["position", "velocity", "effort"], joint.get("name")


def test_the_joints_are_the_node_joints():
    assert set(names(block_joints())) == node_defaults()
    assert len(block_joints()) == len(node_defaults())
    # Jazzy refuses a <ros2_control> joint that is no joint of the URDF.
    kinds = {joint.get("name"): joint.get("type") for joint in robot().findall("joint")}
    for name in JOINT_PARAMETERS[:2]:
        assert kinds[PARAMETERS_BY_NAME[name].default] == "continuous", name
    assert kinds[PARAMETERS_BY_NAME["joints.actuator_name"].default] == "prismatic"


def test_the_node_parameters_match_the_block():
    # load_params refuses a name that is no parameter and validates every value.
    params = load_params(NODE_PARAMS)
    assert {params[name] for name in JOINT_PARAMETERS} == set(names(block_joints()))
    assert params["joints.effort_command_joints"] == tuple(effort_joints())
    # The plugin keeps the last state of a joint its message lacks.
    assert params["joints.publish_actuator"] is True
    assert params["sim.mode"] == "realtime"
    # A bare `clutch_sim:` key would not reach the node in its namespace.
    assert set(read_yaml(NODE_PARAMS, "yaml")) <= {"/**", f"{node_namespace()}/clutch_sim"}


def test_the_controllers_claim_every_effort_once():
    document = read_yaml(CONTROLLERS, "controllers")
    manager = document["controller_manager"]["ros__parameters"]
    assert manager["update_rate"] == load_params(NODE_PARAMS)["sim.publish_rate"] == 1000
    types = controller_types()
    assert types.pop("joint_state_broadcaster") == "joint_state_broadcaster/JointStateBroadcaster"
    claimed = []
    for name, kind in types.items():
        assert kind == FORWARD, name
        section = document[name]["ros__parameters"]
        assert section["interface_name"] == "effort", name
        claimed += section["joints"]
    assert sorted(claimed) == sorted(effort_joints())


def test_the_launch_file_starts_everything_from_the_installed_folder():
    strings = launch_strings()
    files = {s for s in strings if s.endswith((".xacro", ".yaml"))}
    assert files == {XACRO.name, CONTROLLERS.name, NODE_PARAMS.name}
    assert all((FOLDER / name).is_file() for name in files)
    assert {"clutch_sim", "config", "ros2_control"} <= strings  # share/clutch_sim/config/...
    assert set(controller_types()) <= strings  # every controller has a spawner
    node = launch_node("clutch_sim_node")
    assert (node["package"], node["name"], node["namespace"]) == ("clutch_sim", "clutch_sim",
                                                                   "clutch")
    # Namespaced, its joint_state_broadcaster would publish on the node's own joint_states.
    assert "namespace" not in launch_node("ros2_control_node")


def test_setup_installs_the_folder(monkeypatch):
    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    runpy.run_path("setup.py")
    installed = dict(captured["data_files"])["share/clutch_sim/config/ros2_control"]
    shipped = {f"config/ros2_control/{p.name}" for p in FOLDER.iterdir() if p.is_file()}
    assert sorted(installed) == sorted(shipped)

