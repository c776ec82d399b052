"""Reading a standard ROS 2 parameters file into a validated `Params`.

Accepted layouts (as `ros2 run ... --params-file` accepts them):
`clutch_sim: {ros__parameters: {...}}`, `/**: {ros__parameters: {...}}` and a fully
qualified node name such as `/clutch/clutch_sim:`. Nested keys are joined with dots.
"""

import re
from pathlib import Path

import yaml

from clutch_sim.config.parameters import ParameterError, Params, validate

NODE_NAME = "clutch_sim"


class _Loader(yaml.SafeLoader):
    """YAML 1.2 numbers: `1.0e6` and `1e-3` are floats, as the ROS parameter parser reads
    them (PyYAML alone, following YAML 1.1, would read them as strings)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
               r"|[0-9][0-9_]*[eE][-+]?[0-9]+|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


class ConfigFileError(ValueError):
    """A file cannot be read or does not have the expected layout; names the file."""


def read_yaml(path: str | Path, what: str) -> object:
    """Parse a YAML file, turning every failure into one ConfigFileError naming the file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigFileError(f"{what} '{path}': cannot read it ({error.strerror})") from None
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigFileError(f"{what} '{path}': not valid YAML{where}") from None


def flatten(tree: dict, prefix: str = "") -> dict[str, object]:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    flat = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def parameter_values(document: object, path: str | Path) -> dict[str, object]:
    """The dotted-name values for this node found in a parsed parameters file."""
    if not isinstance(document, dict):
        raise ConfigFileError(f"parameters file '{path}': expected a mapping of node names")
    values: dict[str, object] = {}
    for node_key, section in document.items():
        if not _names_this_node(str(node_key)):
            continue
        if not isinstance(section, dict) or not isinstance(
                section.get("ros__parameters"), dict):
            raise ConfigFileError(
                f"parameters file '{path}': '{node_key}' must hold a 'ros__parameters' mapping")
        values.update(flatten(section["ros__parameters"]))
    if not values and document:
        raise ConfigFileError(
            f"parameters file '{path}': no section for node '{NODE_NAME}' "
            f"(expected '{NODE_NAME}:' or '/**:' with 'ros__parameters:')")
    return values


def _names_this_node(key: str) -> bool:
    return key in ("/**", NODE_NAME) or key.rsplit("/", 1)[-1] == NODE_NAME


def load_params(path: str | Path | None, overrides: dict[str, object] | None = None) -> Params:
    """Validated parameters from a file (None: defaults only) with `overrides` on top."""
    values = {} if path is None else parameter_values(read_yaml(path, "parameters file"), path)
    values.update(overrides or {})
    try:
        return validate(values)
    except ParameterError as error:
        if path is not None:
            error.args = (f"{error} (in {path})",)
        raise
