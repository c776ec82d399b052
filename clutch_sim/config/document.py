"""The shipped parameters file, written from the schema: every parameter with its default,
unit, meaning, range and when a change applies.

    python -m clutch_sim.config.document > config/cone_clutch.yaml

A test checks the shipped file is exactly this text, so the file never drifts from the
schema.
"""

import textwrap

from clutch_sim.config.schema import (
    BOOL,
    ENUM,
    FLOAT_LIST,
    PARAMETERS,
    PATH,
    STRING_LIST,
    ParamSpec,
)

HEADER = """\
# clutch_sim parameters: every parameter with its default, unit, range and meaning.
# Use: clutch_sim_node --ros-args --params-file config/cone_clutch.yaml
#      clutch-sim simulate --params config/cone_clutch.yaml --scenario ...
# 'applies' says when a change made while the node runs takes effect: live (next step),
# on_reset (after ~/reset), at_start (read-only while running: restart the node).
# Units are SI, temperatures in kelvin, the cone half angle in degrees. A value outside its
# range is refused with a message naming the parameter, the value and the rule.
/**:
  ros__parameters:
"""
WIDTH = 100


def _float_text(value: float) -> str:
    """repr, with a decimal point where YAML 1.1 (PyYAML) needs one to read a float: 5e-11
    would be a string, 5.0e-11 is a number."""
    text = repr(value)
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def _value_text(spec: ParamSpec) -> str:
    value = spec.default
    if spec.kind == BOOL:
        return "true" if value else "false"
    if spec.kind == FLOAT_LIST:
        return "[" + ", ".join(_float_text(v) for v in value) + "]"
    if spec.kind == STRING_LIST:
        return "[" + ", ".join(value) + "]"
    if spec.kind == PATH and not value:
        return '""'
    if spec.kind == ENUM or isinstance(value, str):
        return str(value)
    return _float_text(value) if isinstance(value, float) else repr(value)


def _comment(spec: ParamSpec) -> str:
    parts = [f"[{spec.unit}] " if spec.unit else "", spec.description]
    if spec.choices:
        parts.append(" (" + " | ".join(spec.choices) + ")")
    if spec.range_text:
        parts.append(f"; {spec.range_text}")
    parts.append(f"; applies {spec.applies}")
    return "".join(parts)


def parameters_file_text() -> str:
    lines, section = [HEADER.rstrip("\n")], None
    for spec in PARAMETERS:
        if spec.section != section:
            section = spec.section
            lines.append(f"    {section}:")
        lines += textwrap.wrap(_comment(spec), WIDTH, initial_indent="      # ",
                               subsequent_indent="      # ", break_on_hyphens=False)
        unset = "# " if spec.implied else ""
        lines.append(f"      {unset}{spec.name.split('.', 1)[1]}: {_value_text(spec)}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(parameters_file_text(), end="")
