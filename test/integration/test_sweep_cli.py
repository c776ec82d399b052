"""`clutch-sim sweep`, `sweep-rerun` and `sweep-review` as a user runs them: one table,
byte for byte the same whatever the number of workers and however often the sweep was
stopped and resumed; the kept bags reproduced by sweep-rerun; the review's figure."""

import csv
import json
import signal
import subprocess
import time

import pytest
import yaml
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from clutch_sim.run.impairment_streams import ImpairmentStream
from support import ROOT, child_env, cli_command, run_cli

PARAMS = ROOT / "config" / "cone_clutch.yaml"
EXAMPLE_CONTROLLER = "clutch_sim.control.closed_loop:engagement_controller"
# A short engagement: the clutch locks within the run unless its limit stops it first
# (1000 J or more into the clutch heats it by 20 K or more: a 310 K limit stops it).
ENGAGEMENT = """\
duration: 0.2
initial: {base_speed: 200.0}
inputs:
  normal_force: [[0.0, 0.0], [0.02, 1500.0]]
"""
OPEN_LOOP_VARY = {"friction.kinetic_coefficient": {"uniform": [0.2, 0.3]},
                  "limits.max_temperature": {"grid": [5000.0, 310.0]},
                  "plant.follower_inertia": {"normal": {"mean": 0.2, "std": 0.05, "min": 0.1,
                                                        "max": 0.3}}}
RUNS = 4  # per grid cell: 8 runs, 4 of them stopped by the temperature limit
CLI_TIMEOUT_S = 60.0


def write_spec(directory, name: str = "spec.yaml", scenario: str = ENGAGEMENT, **document):
    directory.mkdir(exist_ok=True)
    (directory / "scenario.yaml").write_text(scenario)
    spec = {"params": str(PARAMS), "scenario": "scenario.yaml", "runs": RUNS, "seed": 11,
            "vary": OPEN_LOOP_VARY, "keep": "failed", **document}
    path = directory / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def sweep(spec, out, *options: str) -> subprocess.CompletedProcess:
    return run_cli("sweep", str(spec), "--out", str(out), "--quiet", *options,
                   timeout_s=CLI_TIMEOUT_S)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The open-loop sweep on two workers, never stopped: (spec, out, results.csv bytes)."""
    directory = tmp_path_factory.mktemp("reference")
    spec = write_spec(directory)
    out = directory / "out"
    done = sweep(spec, out, "--workers", "2")
    assert done.returncode == 0, done.stderr
    return spec, out, (out / "results.csv").read_bytes()


def read_table(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def test_the_table_has_a_row_per_run_in_index_order_failures_with_reasons(reference):
    spec, out, _ = reference
    with open(out / "results.csv", newline="", encoding="utf-8") as file:
        header = next(csv.reader(file))
    assert header == ["index", *OPEN_LOOP_VARY, "lock_time", "heat", "peak_temperature",
                      "max_slip", "peak_torque_rate", "base.final_speed",
                      "follower.final_speed", "stopped", "failure"]
    rows = read_table(out / "results.csv")
    assert [int(row["index"]) for row in rows] == list(range(2 * RUNS))
    for row in rows:
        # Grid cell index // runs: the first cell's limit, then the second's.
        limited = int(row["index"]) // RUNS == 1
        assert float(row["limits.max_temperature"]) == (310.0 if limited else 5000.0)
        assert 0.1 <= float(row["plant.follower_inertia"]) <= 0.3
        assert row["stopped"] == ("true" if limited else "false")
        assert row["failure"].startswith("plant stopped") == limited
        assert (row["lock_time"] == "") == limited  # stopped before it locked
    # The resolved spec: paths absolute, so sweep-rerun can read it from anywhere.
    resolved = yaml.safe_load((out / "spec.yaml").read_text())
    assert resolved["scenario"] == str((spec.parent / "scenario.yaml").resolve())
    assert list(resolved["vary"]) == list(OPEN_LOOP_VARY)


def test_one_worker_writes_the_same_bytes_as_two(reference, tmp_path):
    spec, _, expected = reference
    done = sweep(spec, tmp_path / "one", "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "one" / "results.csv").read_bytes() == expected


def test_resume_after_a_table_cut_short_completes_it_to_the_same_bytes(reference, tmp_path):
    """A sweep killed while it appended rows: the rows of runs 5 and 2, in the order they
    finished, then half a line."""
    spec, _, expected = reference
    out = tmp_path / "out"
    assert sweep(spec, out, "--workers", "1").returncode == 0
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    (out / "results.csv").write_text(lines[0] + lines[6] + lines[3] + lines[4][:9])
    (out / "bags").rename(tmp_path / "old_bags")
    done = sweep(spec, out, "--resume", "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "(6 run now)" in done.stdout
    assert (out / "results.csv").read_bytes() == expected
    assert sorted(p.name for p in (out / "bags").iterdir()) == ["4", "5", "6", "7"]


def test_resume_after_ctrl_c_completes_the_table_to_the_same_bytes(tmp_path):
    """Ctrl-C stops the sweep between runs, the finished rows kept; --resume runs the rest.
    One worker and many short runs, so it is stopped early."""
    spec = write_spec(tmp_path, runs=15, keep="none",
                      scenario=ENGAGEMENT.replace("0.2", "0.05", 1))
    out = tmp_path / "out"
    process = subprocess.Popen(cli_command("sweep", str(spec), "--out", str(out), "--quiet",
                                           "--workers", "1"),
                               cwd=ROOT, env=child_env(), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + CLI_TIMEOUT_S
        while not (out / "results.csv").exists() or \
                len((out / "results.csv").read_text().splitlines()) < 3:
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=CLI_TIMEOUT_S)
    finally:
        process.kill()
        process.wait(timeout=5)
    assert process.returncode == 130, stderr
    assert "--resume completes it" in stderr
    kept = read_table(out / "results.csv")
    assert 2 <= len(kept) < 30
    assert [int(row["index"]) for row in kept] == sorted(int(row["index"]) for row in kept)
    assert sweep(spec, out, "--resume", "--workers", "2").returncode == 0
    whole = tmp_path / "whole"
    assert sweep(spec, whole, "--workers", "2").returncode == 0
    assert (out / "results.csv").read_bytes() == (whole / "results.csv").read_bytes()


def test_an_existing_directory_needs_resume_and_the_same_spec(reference, tmp_path):
    spec, out, expected = reference
    refused = sweep(spec, out)
    assert refused.returncode == 2
    assert refused.stderr.startswith(f"clutch-sim sweep: error: --out {out}: exists")
    other = write_spec(tmp_path, seed=12)
    refused = sweep(other, out, "--resume")
    assert refused.returncode == 2
    assert "another sweep's spec" in refused.stderr
    assert (out / "results.csv").read_bytes() == expected
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("not a sweep")
    refused = sweep(spec, tmp_path / "notes", "--resume")
    assert refused.returncode == 2
    assert "holds no spec.yaml" in refused.stderr
    assert sorted(path.name for path in (tmp_path / "notes").iterdir()) == ["todo.txt"]


def test_an_invalid_vary_entry_is_refused_before_anything_is_written(tmp_path):
    spec = write_spec(tmp_path, vary={"friction.kinetic_coefficient": {"uniform": [0.2, 0.3]},
                                      "thermal.no_such_temperature": {"grid": [300.0]}})
    refused = sweep(spec, tmp_path / "out")
    assert refused.returncode == 2
    assert refused.stderr.startswith(
        f"clutch-sim sweep: error: sweep spec '{spec}': vary: thermal.no_such_temperature: ")
    assert len(refused.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def bag_messages(bag_dir) -> list[tuple]:
    """Every message of the bag's MCAP file in log-time order: (topic, log and publish time,
    the serialised message), read with the mcap library."""
    (path,) = bag_dir.glob("*.mcap")
    with open(path, "rb") as stream:
        return [(channel.topic, message.log_time, message.publish_time, message.data)
                for _, channel, message in make_reader(stream).iter_messages()]


def bag_metadata(bag_dir, name: str) -> dict:
    (path,) = bag_dir.glob("*.mcap")
    with open(path, "rb") as stream:
        return next(dict(record.metadata) for record in make_reader(stream).iter_metadata()
                    if record.name == name)


def run_mode(bag_dir) -> str:
    return bag_metadata(bag_dir, "clutch_sim.run")["mode"]


def test_sweep_rerun_gives_the_messages_of_a_kept_failed_bag(reference, tmp_path):
    _, out, _ = reference
    assert sorted(path.name for path in (out / "bags").iterdir()) == ["4", "5", "6", "7"]
    done = run_cli("sweep-rerun", str(out), "--index", "5", "--record", str(tmp_path / "again"),
                   "--quiet", timeout_s=CLI_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    kept = bag_messages(out / "bags" / "5")
    assert len(kept) > 100
    assert bag_messages(tmp_path / "again") == kept
    assert run_mode(tmp_path / "again") == "lockstep"
    row = read_table(out / "results.csv")[5]
    for name in ("plant.follower_inertia", "heat", "stopped"):
        assert f"{name:<35} {row[name]}" in done.stdout.splitlines()
    assert f"failure                             {row['failure']}" in done.stdout
    refused = run_cli("sweep-rerun", str(out), "--index", "8", "--record",
                      str(tmp_path / "none"), timeout_s=CLI_TIMEOUT_S)
    assert refused.returncode == 2
    assert "--index 8: the sweep's runs are 0 to 7" in refused.stderr


def test_a_closed_loop_sweep_keeps_triggered_bags_that_sweep_rerun_reproduces(tmp_path):
    """The example controller in the loop, its engagement time varied with the plant."""
    spec = write_spec(tmp_path, scenario="duration: 0.3\ninitial: {base_speed: 200.0}\n",
                      controller=EXAMPLE_CONTROLLER,
                      controller_params={"engagement_time_s": 0.1}, runs=2, keep="all",
                      vary={"friction.kinetic_coefficient": {"uniform": [0.25, 0.3]},
                            "controller.engagement_time_s": {"uniform": [0.05, 0.15]}})
    out = tmp_path / "out"
    done = sweep(spec, out, "--workers", "2")
    assert done.returncode == 0, done.stderr
    rows = read_table(out / "results.csv")
    assert [row["failure"] for row in rows] == ["", ""]
    assert all(row["lock_time"] for row in rows)  # the controller engages the clutch
    assert rows[0]["controller.engagement_time_s"] != rows[1]["controller.engagement_time_s"]
    done = run_cli("sweep-rerun", str(out), "--index", "1", "--record", str(tmp_path / "again"),
                   "--quiet", timeout_s=CLI_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    assert run_mode(out / "bags" / "1") == run_mode(tmp_path / "again") == "triggered"
    assert bag_messages(tmp_path / "again") == bag_messages(out / "bags" / "1")
    # The bag's parameters are the run's: its varied values, the scenario's initial state.
    parameters = bag_metadata(out / "bags" / "1", "clutch_sim.parameters")
    assert parameters["friction.kinetic_coefficient"] == rows[1]["friction.kinetic_coefficient"]
    assert float(parameters["initial.base_speed"]) == 200.0


def test_sweep_review_summarises_and_plots_the_table(reference, tmp_path):
    from matplotlib.image import imread

    from clutch_sim.sweep.review import load_sweep_table
    from clutch_sim.sweep.review_plot import sweep_figure

    _, out, _ = reference
    plot = tmp_path / "sweep.png"
    done = run_cli("sweep-review", str(out), "--plot", str(plot), timeout_s=CLI_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    rows = read_table(out / "results.csv")
    heats = sorted(float(row["heat"]) for row in rows if not row["failure"])
    lines = done.stdout.splitlines()
    assert lines[0] == f"sweep {out}: 8 runs, 4 failed"
    (heat_line,) = [line for line in lines if line.startswith("heat ")]
    assert heat_line.split()[1:3] == [str(len(heats)), "4"]
    assert heat_line.split()[3] == f"{heats[0]:.6g}" and heat_line.split()[-1] == f"{heats[-1]:.6g}"
    image = imread(plot)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    figure = sweep_figure(load_sweep_table(out), "sweep")
    metric_columns = 8  # lock_time .. stopped, final_speeds as two
    assert len(figure.axes) == metric_columns * len(OPEN_LOOP_VARY)


def test_an_impaired_sweep_keeps_bags_with_their_dropped_commands(tmp_path):
    """A kept bag of an impaired run holds its impaired states and the commands its link
    dropped, one `command_dropped` event each (the link's stream says which periods), and
    sweep-rerun gives it again, message for message."""
    params = tmp_path / "impaired.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"impairments": {
        "names": ["force_link", "speed"],
        "force_link": {"topic": "normal_force", "drop_rate": 0.2, "delay": 0.002, "seed": 5},
        "speed": {"topic": "joint_states", "field": "velocity", "joint": "base_shaft",
                  "noise_std": 0.5, "seed": 6}}}}}))
    spec = write_spec(tmp_path, params=str(params), runs=1, keep="all",
                      vary={"friction.kinetic_coefficient": {"grid": [0.3]}})
    out = tmp_path / "out"
    done = sweep(spec, out, "--workers", "1")
    assert done.returncode == 0, done.stderr
    kept = bag_messages(out / "bags" / "0")
    events = [json.loads(deserialize_message(data, String).data)
              for topic, _, _, data in kept if topic.endswith("/events")]
    dropped = [event for event in events if event["action"] == "command_dropped"]
    stream = ImpairmentStream(5, "force_link")
    expected = sum(stream.uniform(k) < 0.2 for k in range(201))  # one command every period
    assert len(dropped) == expected > 10
    assert {event["impairment"] for event in dropped} == {"force_link"}
    assert any(topic.endswith("/truth/impairments/speed") for topic, *_ in kept)
    again = tmp_path / "again"
    done = run_cli("sweep-rerun", str(out), "--index", "0", "--record", str(again), "--quiet",
                   timeout_s=CLI_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    assert bag_messages(again) == kept
