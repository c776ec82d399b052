"""The layers of clutch_sim import one way only, and none of them imports ROS.

config -> model -> run -> bag -> analysis -> sweep: a module may import its own layer and the ones
before it (sim_time and the package root are below them all), never one after it. A
reverse import is the first step towards a cycle; this test names it where it appears.
control (the example engagement controller) stands beside them: it is the controller, not the
plant, so it imports only the package root, sim_time and itself, and no layer imports it."""

import ast
from pathlib import Path

import pytest

from support import ROOT

LAYERS = ("config", "model", "run", "bag", "analysis", "sweep")
INDEPENDENT_LAYERS = ("control",)
ROS_PACKAGES = {"rclpy", "rosidl_runtime_py", "rosbag2_py", "std_msgs", "sensor_msgs",
                "diagnostic_msgs", "rosgraph_msgs", "std_srvs", "builtin_interfaces",
                "rcl_interfaces", "msg_adapters"}
MODULES = sorted((ROOT / "clutch_sim").rglob("*.py"))


def layer_rank(dotted: str) -> int:
    """-1 for the package root and sim_time, else the layer's position."""
    parts = dotted.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else -1


def layer_name(dotted: str) -> str:
    """'' for the package root and sim_time, else the layer's name."""
    parts = dotted.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS + INDEPENDENT_LAYERS else ""


def imported_modules(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.append(node.module)
    return names


def dotted_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: dotted_name(p))
def test_imports_go_one_way_and_never_to_ros(path):
    module = dotted_name(path)
    for name in imported_modules(path):
        assert name.split(".")[0] not in ROS_PACKAGES, f"{module} imports {name}"
        if not name.startswith("clutch_sim."):
            continue
        if {layer_name(name), layer_name(module)} & set(INDEPENDENT_LAYERS):
            assert layer_name(name) in ("", layer_name(module)), (
                f"{module} imports {name}: an independent layer ({', '.join(INDEPENDENT_LAYERS)}) "
                "imports no other layer and no other layer imports it")
        else:
            assert layer_rank(name) <= layer_rank(module), (
                f"{module} (layer {LAYERS[layer_rank(module)]}) imports {name} of a later "
                "layer")


def test_the_bag_reader_and_writer_never_import_each_other():
    bag = ROOT / "clutch_sim" / "bag"
    assert not {"clutch_sim.bag.writer", "clutch_sim.bag.recover"} & set(
        imported_modules(bag / "reader.py"))
    assert "clutch_sim.bag.reader" not in imported_modules(bag / "writer.py")
    assert "clutch_sim.bag.writer" not in imported_modules(bag / "recover.py")

