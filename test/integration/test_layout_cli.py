"""`clutch-sim layout` as a real process: it writes the generator's layouts for the given
parameters and namespace, their topics are the channels of a bag `clutch-sim simulate`
records with those parameters, and a bad input is one line with exit 2."""

import json
from xml.etree import ElementTree

from mcap.reader import make_reader

from clutch_sim.config.params_file import load_params
from clutch_sim.run.viewer_layouts import DIAGNOSTICS_TOPIC, foxglove_text, plotjuggler_text
from support import CONFIG

DCT = CONFIG / "drivelines/dct.yaml"
UPSHIFT = CONFIG / "drivelines/scenarios/dct_upshift.yaml"


def test_writes_the_layouts_of_the_parameters_in_the_namespace(cli, tmp_path):
    foxglove, plotjuggler = tmp_path / "dct.json", tmp_path / "dct.xml"
    foxglove.write_text("an older layout")  # replaced, as --csv and --plot replace theirs
    result = cli("layout", "--params", str(DCT), "--namespace", "/rig",
                 "--foxglove", str(foxglove), "--plotjuggler", str(plotjuggler))
    assert result.returncode == 0, result.stderr
    params = load_params(DCT)
    assert foxglove.read_text(encoding="utf-8") == foxglove_text(params, "/rig")
    assert plotjuggler.read_text(encoding="utf-8") == plotjuggler_text(params, "/rig")
    assert str(foxglove) in result.stdout and str(plotjuggler) in result.stdout


def test_the_layouts_plot_the_topics_of_a_recorded_run(cli, tmp_path):
    foxglove, plotjuggler = tmp_path / "dct.json", tmp_path / "dct.xml"
    assert cli("layout", "--params", str(DCT), "--foxglove", str(foxglove),
               "--plotjuggler", str(plotjuggler)).returncode == 0
    bag = tmp_path / "bag"
    recorded = cli("simulate", "--params", str(DCT), "--scenario", str(UPSHIFT),
                   "--record", str(bag))
    assert recorded.returncode == 0, recorded.stderr
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as stream:
        channels = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    layout = json.loads(foxglove.read_text(encoding="utf-8"))
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", ())]
    assert {path.partition(".")[0] for path in paths} <= channels
    curves = [c.get("name") for c in ElementTree.parse(plotjuggler).getroot().iter("curve")]
    assert all(any(name.startswith(topic + "/") for topic in channels) for name in curves)
    # Only a node publishes diagnostics; a headless run has none to record.
    topics = {c["topicToRender"] for c in layout["configById"].values() if "topicToRender" in c}
    assert topics == {DIAGNOSTICS_TOPIC}


def test_a_bad_parameters_file_is_one_line_and_writes_nothing(cli, tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("clutch_sim:\n  ros__parameters:\n    plant: {base_inertia: -1.0}\n")
    out = tmp_path / "out.json"
    result = cli("layout", "--params", str(params), "--foxglove", str(out))
    assert result.returncode == 2
    assert result.stderr.startswith("clutch-sim layout: error: ")
    assert str(params) in result.stderr and "plant.base_inertia" in result.stderr
    assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.stderr
    assert not out.exists()


def test_without_an_output_or_with_a_relative_namespace_it_refuses(cli, tmp_path):
    nothing = cli("layout", "--params", str(DCT))
    assert nothing.returncode == 2
    assert nothing.stderr.splitlines() == [
        "clutch-sim layout: error: nothing to write: give --foxglove OUT.json, "
        "--plotjuggler OUT.xml or both"]
    out = tmp_path / "out.json"
    relative = cli("layout", "--namespace", "clutch", "--foxglove", str(out))
    assert relative.returncode == 2 and "--namespace" in relative.stderr
    assert "'clutch' is not absolute" in relative.stderr and not out.exists()


def test_an_output_in_a_missing_directory_is_one_line(cli, tmp_path):
    out = tmp_path / "missing" / "out.xml"
    result = cli("layout", "--plotjuggler", str(out))
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1 and str(out) in result.stderr
