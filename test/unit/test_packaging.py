"""Every library the package imports is declared where installers look: package.xml for
rosdep on a Jazzy install, setup.py's install_requires for pip (ROS itself excepted: it
comes from the distribution or the `ros` extra)."""

import ast
import re
import sys

from support import ROOT

# Import name -> the package.xml dependency that brings it. mcap, zstandard and lz4 have no
# rosdep keys: the pip key mcap-ros2-support brings mcap, which brings the other two.
PACKAGE_XML_KEY = {"yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
                   "numpy": "python3-numpy", "pytest": "python3-pytest",
                   "mcap": "mcap-ros2-support", "mcap_ros2": "mcap-ros2-support",
                   "zstandard": "mcap-ros2-support", "lz4": "mcap-ros2-support",
                   "tqdm": "python3-tqdm", "pebble": "python3-pebble"}
# Import name -> its name on PyPI, for setup.py.
PYPI_NAME = {"yaml": "pyyaml", "mcap_ros2": "mcap-ros2-support"}
ROS_IMPORTS = {"rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "sensor_msgs",
               "diagnostic_msgs", "rosgraph_msgs", "std_srvs", "ament_index_python", "launch",
               "launch_ros"}
OWN = {"clutch_sim", "msg_adapters"}
# Import name -> (the setup.py extra that brings it, the project there): imported only by the
# code that needs it (the Dask engine of `clutch-sim sweep --scheduler`), so neither rosdep
# nor a plain pip install is asked for it. distributed brings dask.
OPTIONAL = {"distributed": ("cluster", "distributed"), "dask": ("cluster", "distributed")}


def imported_top_names() -> set[str]:
    names = set()
    for folder in ("clutch_sim", "msg_adapters", "launch"):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names |= {alias.name.split(".")[0] for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - OWN


def imported_required_names() -> set[str]:
    return imported_top_names() - set(OPTIONAL)


def package_xml_dependencies() -> set[str]:
    text = (ROOT / "package.xml").read_text()
    return set(re.findall(r"<(?:exec_)?depend>([^<]+)</", text))


def _setup_keyword(name: str):
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == name:
            return node.value
    raise AssertionError(f"setup.py has no {name}")


def _project_names(items) -> set[str]:
    return {re.split(r"[<>=!~\[ ]", item)[0].lower() for item in items}


def install_requires() -> set[str]:
    return _project_names(ast.literal_eval(item) for item in _setup_keyword(
        "install_requires").elts)


def extras_require() -> dict[str, set[str]]:
    """Each extra's projects (an extra built from a name, like `ros`, is left out)."""
    node = _setup_keyword("extras_require")
    return {ast.literal_eval(key): _project_names(ast.literal_eval(value))
            for key, value in zip(node.keys, node.values, strict=True)
            if isinstance(value, ast.List)}


def test_every_imported_library_is_a_package_xml_dependency():
    declared = package_xml_dependencies()
    for name in sorted(imported_required_names()):
        key = name if name in ROS_IMPORTS else PACKAGE_XML_KEY.get(name)
        assert key is not None, f"{name} is imported but has no package.xml key in this test"
        assert key in declared, f"{name} is imported: package.xml needs <exec_depend>{key}"


def test_every_imported_python_library_is_in_install_requires():
    required = install_requires()
    for name in sorted(imported_required_names() - ROS_IMPORTS):
        assert PYPI_NAME.get(name, name) in required, f"setup.py needs {name}"


def test_every_optional_library_is_in_its_extra_and_the_test_extra():
    extras = extras_require()
    for name in sorted(imported_top_names() & set(OPTIONAL)):
        extra, project = OPTIONAL[name]
        assert project in extras[extra], f"{name} is imported: the {extra} extra needs {project}"
        assert project in extras["test"], f"the test extra needs {project}: CI tests it"

