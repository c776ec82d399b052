"""The shipped actuator configurations (config/actuators/, config/drivelines/dct_hydraulic.yaml)
through `clutch-sim simulate` as real processes: each with its own scenario engages every
clutch through its actuator, the actuator columns present and finite; they install, and the
demo offers the hydraulic DCT."""

import csv
import math
import runpy

import pytest
import setuptools

from msg_adapters.cli.demo import DRIVELINE_SCENARIOS
from support import CONFIG, ROOT

CLUTCH_COLUMNS = ("slip", "clutch_torque", "normal_force", "temperature", "power", "heat",
                  "locked", "engaged", "faulted", "shift_position")
SERVO_COLUMNS = ("actuator_position", "kiss_point", "wear")
HYDRAULIC_COLUMNS = (*SERVO_COLUMNS, "actuator_pressure", "kiss_pressure")
# (parameters, scenario, each clutch's CSV prefix and actuator columns, the clutches locked
# at the end): the DCT's c1 launches and locks, then opens for the upshift to c2.
SHIPPED = [
    ("actuators/hydraulic_wet_clutch.yaml", "actuators/scenarios/hydraulic_fill_and_ramp.yaml",
     {"": HYDRAULIC_COLUMNS}, {""}),
    ("actuators/electromechanical_dry_clutch.yaml",
     "actuators/scenarios/electromechanical_travel_ramp.yaml", {"": SERVO_COLUMNS}, {""}),
    ("drivelines/dct_hydraulic.yaml", "drivelines/scenarios/dct_hydraulic_upshift.yaml",
     {"c1.": HYDRAULIC_COLUMNS, "c2.": HYDRAULIC_COLUMNS}, {"c2."}),
]
SINGLE_CLUTCH_HEADER = ("time", "base_speed", "follower_speed", *CLUTCH_COLUMNS)


def simulate(cli, tmp_path, params: str, scenario: str) -> list[dict[str, str]]:
    out = tmp_path / "run.csv"
    result = cli("simulate", "--params", str(CONFIG / params), "--scenario",
                 str(CONFIG / scenario), "--csv", str(out), timeout_s=60.0)
    assert result.returncode == 0, result.stdout + result.stderr
    with out.open(newline="") as file:
        return list(csv.DictReader(file))


@pytest.mark.parametrize(("params", "scenario", "clutches", "locked_at_end"), SHIPPED,
                         ids=lambda value: value if isinstance(value, str) else None)
def test_each_shipped_actuator_engages_every_clutch_with_its_own_scenario(
        cli, tmp_path, params, scenario, clutches, locked_at_end):
    rows = simulate(cli, tmp_path, params, scenario)
    header = list(rows[0])
    if set(clutches) == {""}:  # the single clutch: today's columns, then the actuator's
        assert header == [*SINGLE_CLUTCH_HEADER, *clutches[""]]
    for prefix, actuator_columns in clutches.items():
        # A clutch's actuator columns come right after its own (a driveline clutch's own
        # end with its drag loss).
        start = header.index(f"{prefix}drag_dissipated" if prefix else "shift_position") + 1
        assert header[start:start + len(actuator_columns)] == [
            prefix + column for column in actuator_columns]
        for row in rows:
            for column in actuator_columns:
                assert math.isfinite(float(row[prefix + column])), (row["time"], column)
        locked = [row[f"{prefix}locked"] == "1" for row in rows]
        assert any(locked), f"{prefix or 'the clutch'} never locks"
        assert locked[-1] == (prefix in locked_at_end), prefix
        # Engaged through the actuator: in contact (at or past the kiss point) from the first
        # engaged row on, until the clutch is released.
        first_engaged = next(i for i, row in enumerate(rows) if row[f"{prefix}engaged"] == "1")
        contact = rows[first_engaged]
        assert float(contact[f"{prefix}actuator_position"]) >= float(
            contact[f"{prefix}kiss_point"])
        assert float(rows[0][f"{prefix}actuator_position"]) == 0.0  # from rest
    if set(clutches) == {""}:
        # Free shafts: the lock conserves angular momentum, J_B w0 / (J_B + J_F).
        last = rows[-1]
        assert float(last["base_speed"]) == float(last["follower_speed"])
        assert float(last["base_speed"]) == pytest.approx(200.0 * 0.1 / 0.3, rel=1e-9)


def test_the_hydraulic_wet_clutch_has_the_documented_kiss_pressure_and_force(cli, tmp_path):
    """What its comments say: kiss at 1.3 bar, 16 bar gives about 1470 N."""
    rows = simulate(cli, tmp_path, *SHIPPED[0][:2])
    last = rows[-1]
    assert float(last["kiss_pressure"]) == pytest.approx(1.3e5, rel=1e-12)
    assert float(last["actuator_pressure"]) == pytest.approx(16e5, rel=1e-3)
    assert float(last["normal_force"]) == pytest.approx(1e-3 * (16e5 - 1.3e5), rel=1e-3)


def test_the_new_folders_install_with_every_file(monkeypatch):
    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    runpy.run_path("setup.py")
    installed = dict(captured["data_files"])
    for folder in ("actuators", "actuators/scenarios"):
        shipped = {f"config/{folder}/{p.name}" for p in (CONFIG / folder).glob("*.yaml")}
        assert shipped and sorted(installed[f"share/clutch_sim/config/{folder}"]) == sorted(
            shipped)
    assert "config/drivelines/dct_hydraulic.yaml" in installed[
        "share/clutch_sim/config/drivelines"]
    assert "config/drivelines/scenarios/dct_hydraulic_upshift.yaml" in installed[
        "share/clutch_sim/config/drivelines/scenarios"]


def test_the_demo_offers_the_hydraulic_dct_with_its_scenario(cli):
    result = cli("demo", "--help", timeout_s=60.0)
    assert result.returncode == 0, result.stderr
    assert "dct_hydraulic" in result.stdout
    assert DRIVELINE_SCENARIOS["dct_hydraulic"] == "dct_hydraulic_upshift.yaml"
    assert (CONFIG / "drivelines/scenarios" / DRIVELINE_SCENARIOS["dct_hydraulic"]).is_file()
