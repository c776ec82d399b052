"""A driveline through `clutch-sim simulate` and the node as real processes: the CSV
contract, the parameters written beside it, and the refusals."""

import csv
import json

import pytest
import yaml
from rosbags.highlevel import AnyReader

from clutch_sim.config.params_file import load_params
from msg_adapters.messages.state_messages import state_types
from support import CONFIG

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
                    for w in ("angle", "speed", "dissipated")]
        + [f"{c}.{column}" for c in ("c1", "c2")
           for column in (*clutch_columns, "drag_dissipated")])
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


def test_a_recorded_driveline_run_reads_back_resimulates_bit_for_bit_and_reviews(cli,
                                                                                 tmp_path):
    bag = tmp_path / "dct_bag"
    result = cli("simulate", "--params", DCT, "--scenario", UPSHIFT, "--record", str(bag))
    assert result.returncode == 0, result.stderr
    # An independent reader sees every clutch's topics and the shafts by name.
    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
        assert {f"/clutch/{c}/{t}" for c in ("c1", "c2")
                for t in ("clutch_torque", "locked", "temperature", "normal_force")} <= topics
        joints = next(c for c in reader.connections if c.topic == "/clutch/joint_states")
        first = next(reader.messages([joints]))
        message = reader.deserialize(first[2], joints.msgtype)
        assert list(message.name) == ["engine", "odd", "even", "output"]
    resimulated = cli("resimulate", str(bag))
    assert resimulated.returncode == 0, resimulated.stdout + resimulated.stderr
    assert "bit-identical" in resimulated.stdout and "c2/clutch_torque" in resimulated.stdout
    review = json.loads(cli("review", str(bag), "--json").stdout)
    assert set(review["clutches"]) == {"c1", "c2"}
    assert review["clutches"]["c1"]["lock_times_s"] and review["clutches"]["c2"]["lock_times_s"]
    assert set(review["final_speeds_rad_s"]) == {"engine", "odd", "even", "output"}
    plot = tmp_path / "dct.png"
    assert cli("review", str(bag), "--plot", str(plot)).returncode == 0
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_review_refuses_to_overlay_a_driveline_on_a_single_clutch_run(cli, tmp_path):
    bags = {}
    for name, params, scenario in (("dct", DCT, UPSHIFT), (
            "single", str(CONFIG / "cone_clutch.yaml"),
            str(CONFIG / "scenarios/engagement.yaml"))):
        bags[name] = tmp_path / name
        assert cli("simulate", "--params", params, "--scenario", scenario, "--record",
                   str(bags[name])).returncode == 0
    result = cli("review", str(bags["dct"]), "--compare", str(bags["single"]), "--plot",
                 str(tmp_path / "both.png"))
    assert result.returncode == 2 and "cannot be overlaid" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_lockstep_driveline_node_records_per_clutch_faults_that_resimulate(lockstep_node,
                                                                             cli, tmp_path):
    bag = tmp_path / "node_bag"
    controller, process = lockstep_node(
        "--params-file", DCT, "-p", "record.enabled:=true", "-p", f"record.path:={bag}",
        "-p", "faults.enabled:=true", "-p", "faults.trigger:=external", "-p",
        "faults.behavior:=cannot_transmit_power", state_topics=state_types(load_params(DCT)),
        services=("c1/trigger_fault", "c1/reset_fault"))
    controller.publish("c1/normal_force", 2000.0)
    controller.publish("engine/torque", 40.0)
    controller.step(50)
    assert controller.call("c1/trigger_fault").success
    state = controller.step(50)
    assert state["c1/faulted"].data and not state["c2/faulted"].data
    assert controller.call("c1/reset_fault").success
    controller.step(20)
    code, _ = process.stop()
    assert code == 0
    resimulated = cli("resimulate", str(bag))
    assert resimulated.returncode == 0, resimulated.stdout + resimulated.stderr
    review = json.loads(cli("review", str(bag), "--json").stdout)
    assert review["clutches"]["c1"]["fault_times_s"] and not review["clutches"]["c2"][
        "fault_times_s"]
    assert review["clutches"]["c1"]["fault_cleared_times_s"]
