"""A driveline through `clutch-sim simulate` and the node as real processes: the CSV
contract, the parameters written beside it, and the refusals."""

import csv

import pytest
import yaml

from support import CONFIG, ChildProcess, node_command, unique_domain_id

DCT = str(CONFIG / "drivelines/dct.yaml")
UPSHIFT = str(CONFIG / "drivelines/scenarios/dct_upshift.yaml")


def test_simulate_writes_the_driveline_columns_and_the_resolved_parameters(cli, tmp_path):
    out = tmp_path / "dct.csv"
    result = cli("simulate", "--params", DCT, "--scenario", UPSHIFT, "--csv", str(out))
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(out.open()))
    clutch_columns = ["slip", "clutch_torque", "normal_force", "temperature", "power", "heat",
                      "locked", "engaged", "faulted", "shift_position"]
    assert list(rows[0]) == (
        ["time"] + [f"{s}.{w}" for s in ("engine", "odd", "even", "output")
                    for w in ("angle", "speed")]
        + [f"{c}.{column}" for c in ("c1", "c2") for column in clutch_columns])
    assert len(rows) == 1501
    locked = {c: [r[f"{c}.locked"] for r in rows] for c in ("c1", "c2")}
    assert "1" in locked["c1"] and locked["c2"][-1] == "1"  # launch on c1, end on c2
    last = rows[-1]
    # Both gears hold at every row: odd = 3.5 x output, even = 2 x output.
    for row in rows[::100]:
        output = float(row["output.speed"])
        assert float(row["odd.speed"]) == approx(3.5 * output)
        assert float(row["even.speed"]) == approx(2.0 * output)
    assert float(last["c2.slip"]) == 0.0
    assert "c1 (engine -> odd)" in result.stdout and "c2 (engine -> even)" in result.stdout
    written = yaml.safe_load((tmp_path / "dct.parameters.yaml").read_text())
    assert written["parameters"]["shafts.engine.inertia"] == 0.2
    assert written["clutches"]["c1"]["friction.kinetic_coefficient"] == 0.28
    assert written["clutches"]["c2"]["friction.kinetic_coefficient"] == 0.30
    assert written["clutches"]["c2"]["thermal.mass"] == 60.0


def approx(value: float):
    return pytest.approx(value, rel=1e-9, abs=1e-9)


def test_simulate_refuses_an_input_the_driveline_does_not_have(cli, tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("duration: 0.1\ninputs:\n  normal_force: [[0.0, 100.0]]\n")
    out = tmp_path / "out.csv"
    result = cli("simulate", "--params", DCT, "--scenario", str(scenario), "--csv", str(out))
    assert result.returncode == 2
    assert "inputs.normal_force" in result.stderr and "c1/normal_force" in result.stderr
    assert "Traceback" not in result.stderr and not out.exists()


def test_simulate_refuses_a_scenario_initial_block_with_a_driveline(cli, tmp_path):
    scenario = tmp_path / "initial.yaml"
    scenario.write_text("duration: 0.1\ninitial: {base_speed: 10.0}\n")
    result = cli("simulate", "--params", DCT, "--scenario", str(scenario))
    assert result.returncode == 2 and "initial:" in result.stderr
    assert "shafts.*.initial_speed" in result.stderr


def test_simulate_refuses_to_record_a_driveline_before_writing_anything(cli, tmp_path):
    bag = tmp_path / "bag"
    result = cli("simulate", "--params", DCT, "--scenario", UPSHIFT, "--record", str(bag))
    assert result.returncode == 2 and "--record" in result.stderr
    assert not bag.exists()


def test_the_node_refuses_to_record_a_driveline_by_name(tmp_path):
    process = ChildProcess(node_command("--params-file", DCT, "-p", "record.enabled:=true",
                                        "-p", f"record.path:={tmp_path / 'bag'}"),
                           unique_domain_id())
    assert process.finish(timeout_s=60) == 2
    assert "record.enabled" in process.stderr and "driveline" in process.stderr
    assert "Traceback" not in process.stderr and not (tmp_path / "bag").exists()
