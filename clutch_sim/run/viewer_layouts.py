"""Layouts for viewing a run in Foxglove and in PlotJuggler, made from the topics the node
publishes for a parameter set (recording_names.run_topic_names).

Per clutch: its shaft speeds (ground's is zero: no joint) and slip, normal force, clutch
torque, temperature, the locked, engaged and faulted lanes and, in Foxglove, its /diagnostics
status. A driveline gets a tab of its shafts' speeds and efforts, a tab of its springs'
torques and twists if it has springs, and a tab per clutch. The shipped files config/foxglove/
clutch_sim.json and config/plotjuggler/clutch_sim.xml are these layouts of the default
parameters in the shipped launch file's namespace; `clutch-sim layout` writes them for any.
"""

import json
from dataclasses import dataclass
from xml.etree import ElementTree

from clutch_sim.config.joints import shaft_joints
from clutch_sim.config.speed_constraints import GROUND
from clutch_sim.run.recording_names import clutch_status_name, run_topic_names

DEFAULT_NAMESPACE = "/clutch"  # the shipped launch file's
DEFAULT_NODE = "clutch_sim"
DIAGNOSTICS_TOPIC = "/diagnostics"  # the node's DiagnosticArray, outside its namespace
DIAGNOSTICS_HARDWARE_ID = "clutch_sim"


@dataclass(frozen=True)
class Series:
    """One plotted value: a field of a topic's message, `joint` (index, name) for a
    JointState array's entry."""

    label: str
    topic: str
    field: str
    joint: tuple[int, str] | None = None

    def foxglove_path(self) -> str:
        """Foxglove's message path: `/clutch/joint_states.velocity[0]`, `/clutch/slip.data`."""
        index = "" if self.joint is None else f"[{self.joint[0]}]"
        return f"{self.topic}.{self.field}{index}"

    def plotjuggler_name(self) -> str:
        """PlotJuggler's ROS 2 series name: `/clutch/joint_states/<joint>/velocity` (it
        names a JointState's entries by joint), `/clutch/slip/data`."""
        joint = "" if self.joint is None else f"/{self.joint[1]}"
        return f"{self.topic}{joint}/{self.field}"


@dataclass(frozen=True)
class Panel:
    """A plot (`lanes`: the booleans as state lanes, where the viewer has them)."""

    key: str  # unique within its tab
    title: str
    series: tuple[Series, ...]
    lanes: bool = False


@dataclass(frozen=True)
class Tab:
    """The shafts' or a clutch's plots, with the clutch's diagnostics status."""

    title: str
    key: str  # unique in the layout: the prefix of its panels' keys
    plots: tuple[Panel, ...]
    status_name: str = ""  # the clutch's /diagnostics status; '' for the shafts tab


def _joint_series(topics: dict[str, str], joints: tuple[str, ...], joint: str, field: str,
                  what: str) -> Series:
    return Series(f"{joint} {what}", topics["joint_states"], field, (joints.index(joint), joint))


def _clutch_tab(topics: dict[str, str], joints: tuple[str, ...], name: str, shafts: tuple,
                node_path: str) -> Tab:
    """A clutch's plots: `name` '' for the single clutch, `shafts` its (base, follower),
    either of which may be ground (a brake's: no joint, nothing to plot)."""
    prefix = f"{name}/" if name else ""

    def value(signal: str, field: str = "data") -> Series:
        return Series(signal, topics[prefix + signal], field)

    plots = (
        Panel("speeds", "speeds and slip (rad/s)",
              (*(_joint_series(topics, joints, shaft, "velocity", "speed") for shaft in shafts
                 if shaft != GROUND), value("slip"))),
        Panel("force", "applied normal force (N)", (value("applied_normal_force"),)),
        Panel("torque", "clutch torque (N m)", (value("clutch_torque"),)),
        Panel("temperature", "temperature (°C)", (value("temperature", "temperature"),)),
        Panel("state", "state", tuple(value(flag) for flag in ("locked", "engaged", "faulted")),
              lanes=True),
    )
    title = f"clutch {name}" if name else "clutch"
    return Tab(title, title.replace(" ", "_"), plots, clutch_status_name(node_path, name))


def _shafts_tab(topics: dict[str, str], joints: tuple[str, ...]) -> Tab:
    return Tab("shafts", "shafts", (
        Panel("speeds", "shaft speeds (rad/s)",
              tuple(_joint_series(topics, joints, j, "velocity", "speed") for j in joints)),
        Panel("efforts", "shaft efforts (N m)",
              tuple(_joint_series(topics, joints, j, "effort", "effort") for j in joints)),
    ))


def _springs_tab(topics: dict[str, str], springs) -> Tab:
    def plot(topic: str, title: str) -> Panel:
        return Panel(f"{topic}s", title, tuple(Series(f"{spring.name} {topic}",
                                                      topics[f"{spring.name}/{topic}"], "data")
                                               for spring in springs))

    return Tab("springs", "springs", (plot("torque", "spring torques (N m)"),
                                      plot("twist", "spring twists (rad)")))


def layout_tabs(params, namespace: str = DEFAULT_NAMESPACE,
                node_name: str = DEFAULT_NODE) -> tuple[Tab, ...]:
    """What both viewers show of a run of the validated `params` in `namespace`: one tab
    for the single clutch; a driveline's shafts, its springs (if any), then each clutch."""
    topics = run_topic_names(namespace, node_name, params)
    node_path = f"{namespace.rstrip('/')}/{node_name}"
    joints = shaft_joints(params)
    driveline = params.driveline
    if driveline is None:
        return (_clutch_tab(topics, joints, "", joints, node_path),)
    springs = (_springs_tab(topics, driveline.springs),) if driveline.springs else ()
    return (_shafts_tab(topics, joints), *springs,
            *(_clutch_tab(topics, joints, c.name, (c.base, c.follower), node_path)
              for c in driveline.clutches))


# Foxglove ------------------------------------------------------------------------------------
def _foxglove_plot(panel: Panel) -> dict:
    if panel.lanes:
        return {"foxglovePanelTitle": panel.title, "isSynced": True,
                "paths": [{"value": s.foxglove_path(), "label": s.label,
                           "timestampMethod": "receiveTime"} for s in panel.series]}
    return {"foxglovePanelTitle": panel.title, "isSynced": True, "xAxisVal": "timestamp",
            "showLegend": True, "legendDisplay": "floating", "showXAxisLabels": True,
            "showYAxisLabels": True,
            "paths": [{"value": s.foxglove_path(), "label": s.label, "enabled": True,
                       "timestampMethod": "receiveTime"} for s in panel.series]}


def _split(direction: str, ids: list) -> str | dict:
    """Foxglove's layout tree of `ids` side by side ('row') or stacked ('column'), equal
    shares: a binary tree whose first child takes 1/n."""
    if len(ids) == 1:
        return ids[0]
    return {"direction": direction, "first": ids[0], "second": _split(direction, ids[1:]),
            "splitPercentage": 100.0 / len(ids)}


def _foxglove_tab(tab: Tab, configs: dict) -> str | dict:
    """Fill `configs` with the tab's panels; return its layout tree: the plots in a column
    on the left, the state lanes and diagnostics on the right."""
    plots, side = [], []
    for panel in tab.plots:
        panel_id = ("StateTransitions!" if panel.lanes else "Plot!") + f"{tab.key}_{panel.key}"
        configs[panel_id] = _foxglove_plot(panel)
        (side if panel.lanes else plots).append(panel_id)
    if tab.status_name:
        status_id = f"DiagnosticStatusPanel!{tab.key}"
        configs[status_id] = {"topicToRender": DIAGNOSTICS_TOPIC,
                              "selectedHardwareId": DIAGNOSTICS_HARDWARE_ID,
                              "selectedName": tab.status_name, "collapsedSections": []}
        summary_id = f"DiagnosticSummary!{tab.key}"
        configs[summary_id] = {"topicToRender": DIAGNOSTICS_TOPIC, "minLevel": 0,
                               "pinnedIds": [], "sortByLevel": True,
                               "hardwareIdFilter": DIAGNOSTICS_HARDWARE_ID}
        side += [status_id, summary_id]
    if not side:
        return _split("column", plots)
    return {"direction": "row", "first": _split("column", plots),
            "second": _split("column", side), "splitPercentage": 65.0}


def foxglove_layout(params, namespace: str = DEFAULT_NAMESPACE,
                    node_name: str = DEFAULT_NODE) -> dict:
    """A layout as Foxglove exports and imports it (configById and the layout tree); a
    driveline's tabs in a Tab panel."""
    configs: dict[str, dict] = {}
    tabs = layout_tabs(params, namespace, node_name)
    trees = [_foxglove_tab(tab, configs) for tab in tabs]
    if len(tabs) == 1:
        tree = trees[0]
    else:
        tree = "Tab!tabs"
        configs[tree] = {"activeTabIdx": 0, "tabs": [
            {"title": tab.title, "layout": layout} for tab, layout in zip(tabs, trees,
                                                                          strict=True)]}
    return {"configById": configs, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def foxglove_text(params, namespace: str = DEFAULT_NAMESPACE,
                  node_name: str = DEFAULT_NODE) -> str:
    """The layout file's text (UTF-8: the titles' units)."""
    return json.dumps(foxglove_layout(params, namespace, node_name), indent=2,
                      ensure_ascii=False) + "\n"


# PlotJuggler ---------------------------------------------------------------------------------
def _plotjuggler_tab(parent: ElementTree.Element, tab: Tab) -> None:
    """A tab of the plots stacked, the booleans as 0/1 lines (PlotJuggler has no lanes)."""
    element = ElementTree.SubElement(parent, "Tab", tab_name=tab.title, containers="1")
    container = ElementTree.SubElement(element, "Container")
    share = f"{1.0 / len(tab.plots):.6f}"
    splitter = ElementTree.SubElement(container, "DockSplitter", orientation="-",
                                      count=str(len(tab.plots)),
                                      sizes=";".join([share] * len(tab.plots)))
    for panel in tab.plots:
        area = ElementTree.SubElement(splitter, "DockArea", name=panel.title)
        plot = ElementTree.SubElement(area, "plot", mode="TimeSeries", style="Lines",
                                      flip_x="false", flip_y="false")
        ElementTree.SubElement(plot, "range", left="0", right="1", bottom="0", top="1")
        ElementTree.SubElement(plot, "limitY")
        for series in panel.series:
            ElementTree.SubElement(plot, "curve", name=series.plotjuggler_name())


def plotjuggler_text(params, namespace: str = DEFAULT_NAMESPACE,
                     node_name: str = DEFAULT_NODE) -> str:
    """A PlotJuggler layout file (File > Load layout): a tab per Tab of layout_tabs."""
    root = ElementTree.Element("root")
    widget = ElementTree.SubElement(root, "tabbed_widget", name="Main Window",
                                    parent="main_window")
    for tab in layout_tabs(params, namespace, node_name):
        _plotjuggler_tab(widget, tab)
    ElementTree.SubElement(widget, "currentTabIndex", index="0")
    ElementTree.SubElement(root, "use_relative_time_offset", enabled="1")
    ElementTree.indent(root, space=" ")
    return ("<?xml version='1.0' encoding='UTF-8'?>\n"
            + ElementTree.tostring(root, encoding="unicode") + "\n")
