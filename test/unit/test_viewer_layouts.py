"""The Foxglove and PlotJuggler layouts: the shipped files are the generator's, and every
value they plot is a field of a message the node publishes for those parameters, read
from real encoded messages; the diagnostics panels name statuses the node sends."""

import ast
import json
import re
from xml.etree import ElementTree

import pytest
from rclpy.serialization import deserialize_message

from clutch_sim.config.params_file import load_params
from clutch_sim.run.recording_names import run_topic_names, state_roles
from clutch_sim.run.session import Session
from clutch_sim.run.viewer_layouts import (
    DEFAULT_NAMESPACE,
    DEFAULT_NODE,
    DIAGNOSTICS_HARDWARE_ID,
    DIAGNOSTICS_TOPIC,
    foxglove_layout,
    foxglove_text,
    plotjuggler_text,
)
from msg_adapters.messages.state_messages import StateEncoder, state_types
from support import CONFIG, ROOT, StubNode

REGENERATE = ("regenerate: clutch-sim layout --foxglove config/foxglove/clutch_sim.json "
              "--plotjuggler config/plotjuggler/clutch_sim.xml")
PARAMS_FILES = [None, "drivelines/dct.yaml", "drivelines/chain.yaml",
                "actuators/hydraulic_wet_clutch.yaml"]
CLUTCH_SIGNALS = ("slip", "applied_normal_force", "clutch_torque", "temperature", "locked",
                  "engaged", "faulted")


def params_of(relative):
    return load_params(None if relative is None else CONFIG / relative)


def test_the_shipped_files_are_the_layouts_of_the_default_parameters():
    params = load_params(None)
    shipped_json = (CONFIG / "foxglove/clutch_sim.json").read_text(encoding="utf-8")
    shipped_xml = (CONFIG / "plotjuggler/clutch_sim.xml").read_text(encoding="utf-8")
    assert shipped_json == foxglove_text(params), REGENERATE
    assert shipped_xml == plotjuggler_text(params), REGENERATE


def test_the_default_namespace_and_node_are_the_shipped_launch_files():
    tree = ast.parse((ROOT / "launch/clutch_sim.launch.py").read_text())
    node = next(call for call in ast.walk(tree)
                if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node")
    keywords = {k.arg: k.value.value for k in node.keywords if isinstance(k.value, ast.Constant)}
    assert "/" + keywords["namespace"] == DEFAULT_NAMESPACE
    assert keywords["name"] == DEFAULT_NODE


class PublishedMessages:
    """One tick's state messages of a plant with `params`, decoded, by absolute topic."""

    def __init__(self, params, namespace=DEFAULT_NAMESPACE):
        names = run_topic_names(namespace, DEFAULT_NODE, params)
        types = state_types(params)
        encoded = StateEncoder(params, "clutch_sim").encode(Session(params).last_sample)
        self.by_topic = {names[role]: deserialize_message(encoded[role], types[role])
                         for role in state_roles(params) if role in encoded}

    def foxglove_value(self, path: str):
        """A Foxglove message path (`/ns/topic.field` or `.field[index]`) on its message."""
        topic, _, field = path.partition(".")
        name, index = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", field).groups()
        value = getattr(self.by_topic[topic], name)
        return value if index is None else value[int(index)]

    def plotjuggler_value(self, series: str):
        """A PlotJuggler series name: `/ns/topic/field`, a JointState's `/joint/field`."""
        topic = max((t for t in self.by_topic if series.startswith(t + "/")), key=len)
        message, rest = self.by_topic[topic], series[len(topic) + 1:]
        if "/" in rest:
            joint, field = rest.split("/")
            return getattr(message, field)[list(message.name).index(joint)]
        return getattr(message, rest)


def foxglove_paths(layout: dict) -> list[dict]:
    return [path for config in layout["configById"].values() for path in config.get("paths", ())]


def panel_ids(tree) -> list[str]:
    """The panels a Foxglove layout tree places, into Tab panels' tabs."""
    if tree is None:
        return []
    if isinstance(tree, str):
        return [tree]
    return panel_ids(tree["first"]) + panel_ids(tree["second"])


@pytest.mark.parametrize("relative", PARAMS_FILES)
def test_every_foxglove_path_reads_a_published_message(relative):
    params = params_of(relative)
    messages = PublishedMessages(params)
    for path in foxglove_paths(foxglove_layout(params)):
        value = messages.foxglove_value(path["value"])
        assert isinstance(value, float | bool), path
        velocity = re.fullmatch(r"(.+)\.velocity\[(\d+)\]", path["value"])
        if velocity:  # the label names the joint at that index
            joint_states = messages.by_topic[velocity[1]]
            assert joint_states.name[int(velocity[2])] == path["label"].removesuffix(" speed")


@pytest.mark.parametrize("relative", PARAMS_FILES)
def test_every_plotjuggler_curve_reads_a_published_message(relative):
    params = params_of(relative)
    messages = PublishedMessages(params, "/rig")
    root = ElementTree.fromstring(plotjuggler_text(params, "/rig"))
    curves = [curve.get("name") for curve in root.iter("curve")]
    assert curves
    for name in curves:
        assert isinstance(messages.plotjuggler_value(name), float | bool), name


@pytest.mark.parametrize("relative", PARAMS_FILES)
def test_each_clutch_shows_all_its_signals_and_a_driveline_every_shaft(relative):
    params = params_of(relative)
    names = run_topic_names(DEFAULT_NAMESPACE, DEFAULT_NODE, params)
    prefixes = [""] if params.driveline is None else [f"{c.name}/"
                                                       for c in params.driveline.clutches]
    layout = foxglove_layout(params)
    plotted = {path["value"].partition(".")[0] for path in foxglove_paths(layout)}
    assert plotted >= {names[prefix + signal] for prefix in prefixes for signal in CLUTCH_SIGNALS}
    shafts = 2 if params.driveline is None else len(params.driveline.shafts)
    velocities = {path["value"] for path in foxglove_paths(layout) if ".velocity[" in path["value"]}
    assert velocities == {f"{names['joint_states']}.velocity[{i}]" for i in range(shafts)}


def clutch_named_shafts(tmp_path):
    """The dual-clutch transmission with c1 named as the shafts' tab is."""
    path = tmp_path / "named.yaml"
    path.write_text((CONFIG / "drivelines/dct.yaml").read_text().replace("c1", "shafts"))
    return load_params(path)


@pytest.mark.parametrize("relative", [*PARAMS_FILES, "named"])
def test_the_foxglove_layout_places_each_panel_once(relative, tmp_path):
    params = clutch_named_shafts(tmp_path) if relative == "named" else params_of(relative)
    layout = json.loads(foxglove_text(params))
    placed = panel_ids(layout["layout"])
    for config in layout["configById"].values():
        for tab in config.get("tabs", ()):
            placed += panel_ids(tab["layout"])
    assert sorted(placed) == sorted(layout["configById"])
    assert all(re.fullmatch(r"[A-Za-z]+![\w]+", panel_id) for panel_id in placed)


@pytest.mark.parametrize("relative", PARAMS_FILES)
def test_the_diagnostics_panels_select_statuses_the_node_sends(relative):
    from clutch_sim.run.commands import CommandHealth
    from clutch_sim.run.loop_health import LoopHealth
    from msg_adapters.diagnostics import diagnostics_message

    params = params_of(relative)
    clutches = [] if params.driveline is None else [c.name for c in params.driveline.clutches]
    message = diagnostics_message(StubNode(clutches), Session(params).last_sample,
                                  CommandHealth(), LoopHealth(1_000_000), "realtime", "", "")
    sent = {(status.hardware_id, status.name) for status in message.status}
    configs = foxglove_layout(params)["configById"].items()
    selected = [(c["selectedHardwareId"], c["selectedName"]) for panel_id, c in configs
                if panel_id.startswith("DiagnosticStatusPanel!")]
    assert len(selected) == max(1, len(clutches))
    assert set(selected) <= sent
    summaries = [c for panel_id, c in configs if panel_id.startswith("DiagnosticSummary!")]
    assert summaries and all(c["topicToRender"] == DIAGNOSTICS_TOPIC
                             and c["hardwareIdFilter"] == DIAGNOSTICS_HARDWARE_ID
                             for c in summaries)
