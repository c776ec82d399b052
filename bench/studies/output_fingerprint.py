"""Fingerprint what the shipped scenarios produce, to show a refactoring changed nothing.

Runs `clutch-sim simulate --csv --record` for every shipped scenario (with the parameters
file it is written for) and writes one JSON file: each CSV's bytes as a SHA-256, and each
bag's messages in file order (topic, log time, publish time, sequence, SHA-256 of the data),
its schemas, channels and metadata records, read with the `mcap` library's own reader. The
wall-clock start time in `clutch_sim.run` is left out, since it is the one thing that differs
between two runs. Run it at two commits and compare the files:

    python bench/studies/output_fingerprint.py --out before.json   # at the old commit
    python bench/studies/output_fingerprint.py --out after.json    # at the new one
    cmp before.json after.json
"""

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
# (parameters file or None for the defaults, scenario): every shipped scenario once, and the
# default engagement with every shipped friction model.
CASES = [
    (None, "engagement.yaml"),
    (None, "lock_and_breakaway.yaml"),
    ("conserving_port.yaml", "shift_force.yaml"),
    ("friction_velocity.yaml", "engagement.yaml"),
    ("friction_temperature.yaml", "engagement.yaml"),
    ("friction_temperature_velocity.yaml", "engagement.yaml"),
]
WALL_CLOCK_KEYS = {"started_at"}


def fault_params(directory: Path) -> Path:
    """The parameters fault_cannot_unlock.yaml says it is written for."""
    path = directory / "faults.yaml"
    path.write_text("clutch_sim:\n  ros__parameters:\n    faults:\n      enabled: true\n"
                    "      behavior: cannot_unlock\n      trigger: external\n")
    return path


def bag_fingerprint(bag_dir: Path) -> dict:
    (mcap_path,) = bag_dir.glob("*.mcap")
    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        messages = [[channel.topic, message.log_time, message.publish_time, message.sequence,
                     hashlib.sha256(message.data).hexdigest()]
                    for _schema, channel, message in reader.iter_messages(log_time_order=False)]
        stream.seek(0)
        metadata = {record.name: {key: value for key, value in record.metadata.items()
                                  if key not in WALL_CLOCK_KEYS}
                    for record in make_reader(stream).iter_metadata()}
    return {
        "schemas": {schema.name: hashlib.sha256(schema.data).hexdigest()
                    for schema in summary.schemas.values()},
        "channels": [[channel.topic, channel.message_encoding, channel.metadata]
                     for channel in summary.channels.values()],
        "messages": messages,
        "metadata": metadata,
    }


def run_case(params: Path | None, scenario: Path, directory: Path) -> dict:
    csv_path, bag_dir = directory / "run.csv", directory / "bag"
    command = [sys.executable, "-m", "msg_adapters.cli", "simulate", "--scenario",
               str(scenario), "--csv", str(csv_path), "--record", str(bag_dir)]
    if params:
        command += ["--params", str(params)]
    subprocess.run(command, cwd=ROOT, check=True, capture_output=True, timeout=300)
    return {"csv_sha256": hashlib.sha256(csv_path.read_bytes()).hexdigest(),
            "bag": bag_fingerprint(bag_dir)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        cases = [(CONFIG / p if p else None, CONFIG / "scenarios" / s) for p, s in CASES]
        cases.append((fault_params(Path(tmp)), CONFIG / "scenarios" / "fault_cannot_unlock.yaml"))
        for index, (params, scenario) in enumerate(cases):
            directory = Path(tmp) / str(index)
            directory.mkdir()
            key = f"{params.name if params else 'defaults'} + {scenario.name}"
            results[key] = run_case(params, scenario, directory)
            print(f"{key}: {len(results[key]['bag']['messages'])} messages")
    Path(args.out).write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
