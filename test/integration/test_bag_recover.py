"""recover(): bags from a SIGKILLed writer, truncated files, complete bags, the CLI."""

import os
import select
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from clutch_sim.bag import BagError, BagWriter, qos_profile, recover
from msg_adapters.cli.main import main
from msg_adapters.cli.progress import ProgressBar
from msg_adapters.messages.definitions import message_definition, type_description_hash
from support import child_env

FLOAT64 = "std_msgs/msg/Float64"
KILL_WINDOW_NS = 1_000_000_000  # data up to 1 s before the kill must survive
CHILD_TIMEOUT_S = 20.0

# Writes Float64 messages 0, 1, 2, ... at about 2 kHz until killed (or 15 s pass), each
# with log time = wall-clock time.time_ns(), so the parent can compare with its kill time.
WRITER_CHILD = textwrap.dedent(
    """
    import struct, sys, time
    from clutch_sim.bag import BagWriter, qos_profile
    from msg_adapters.messages.definitions import message_definition

    writer = BagWriter(sys.argv[1], flush_interval_s=0.5)
    channel = writer.add_topic(
        "/clutch/torque", "std_msgs/msg/Float64",
        message_definition("std_msgs/msg/Float64"), [qos_profile()],
    )
    print("writing", flush=True)
    period_s, due_s = 0.0005, time.monotonic()
    stop_s = due_s + 15.0
    i = 0
    while time.monotonic() < stop_s:
        writer.write(channel, b"\\0\\1\\0\\0" + struct.pack("<d", i), time.time_ns())
        i += 1
        due_s += period_s
        time.sleep(max(0.0, due_s - time.monotonic()))
    """
)


def float64_cdr(value):
    return b"\0\1\0\0" + struct.pack("<d", value)


def read_bag(bag_dir):
    """[(topic, log time ns, value)] of a Float64 bag, read with rosbags."""
    with AnyReader([Path(bag_dir)]) as reader:
        return [
            (c.topic, t, reader.deserialize(raw, c.msgtype).data) for c, t, raw in reader.messages()
        ]


def mcap_values(mcap_path):
    """The Float64 values of an MCAP file in log-time order, read through its index."""
    with open(mcap_path, "rb") as stream:
        messages = make_reader(stream).iter_messages()
        return [struct.unpack_from("<d", message.data, 4)[0] for _, _, message in messages]


def write_float_bag(bag_dir, count, **options):
    """A closed bag with ``count`` messages on /a and /b, flushing after every message."""
    with BagWriter(bag_dir, flush_interval_s=1e-9, **options) as writer:
        channels = [
            writer.add_topic(
                topic,
                FLOAT64,
                message_definition(FLOAT64),
                [qos_profile()],
                type_description_hash(FLOAT64),
            )
            for topic in ("/a", "/b")
        ]
        for i in range(count):
            writer.write(channels[i % 2], float64_cdr(i), 1_000 + i)
            if i % 10 == 0:
                writer.add_metadata(f"note{i}", {"i": str(i)})
    return Path(bag_dir) / f"{Path(bag_dir).name}_0.mcap"


def kill_writer_after(bag_dir, seconds):
    """Run WRITER_CHILD on ``bag_dir``, SIGKILL it after ``seconds``; return the kill time (ns)."""
    env = child_env()
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER_CHILD, str(bag_dir)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        ready, _, _ = select.select([child.stdout], [], [], CHILD_TIMEOUT_S)
        line = child.stdout.readline() if ready else b""
        assert line == b"writing\n", child.stderr.read() if child.poll() is not None else line
        time.sleep(seconds)
        kill_ns = time.time_ns()
        child.send_signal(signal.SIGKILL)
        assert child.wait(timeout=CHILD_TIMEOUT_S) == -signal.SIGKILL
        return kill_ns
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(timeout=CHILD_TIMEOUT_S)
        child.stdout.close()
        child.stderr.close()


def test_recovers_a_sigkilled_writer_up_to_one_second_before_the_kill(tmp_path):
    bag_dir = tmp_path / "killed"
    kill_ns = kill_writer_after(bag_dir, 2.0)
    assert not (bag_dir / "metadata.yaml").exists()

    report = recover(bag_dir)

    assert not report.already_complete
    assert report.incomplete_copy == bag_dir / "killed_0.mcap.incomplete"
    messages = read_bag(bag_dir)
    assert report.messages_per_topic == {"/clutch/torque": len(messages)}
    assert len(messages) > 1000  # about 2 s at 2 kHz
    assert [value for _, _, value in messages] == [float(i) for i in range(len(messages))]
    last_write_ns = messages[-1][1]
    assert kill_ns - KILL_WINDOW_NS < last_write_ns < kill_ns
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(messages)
    assert info["starting_time"]["nanoseconds_since_epoch"] == messages[0][1]
    assert info["duration"]["nanoseconds"] == last_write_ns - messages[0][1]
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"] == [
        qos_profile()
    ]


def test_a_complete_bag_is_reported_and_left_unchanged(tmp_path):
    mcap_path = write_float_bag(tmp_path / "done", 25)
    before = mcap_path.read_bytes()
    report = recover(tmp_path / "done")
    assert report.already_complete
    assert report.messages_per_topic == {"/a": 13, "/b": 12}
    assert report.total_messages == 25
    assert mcap_path.read_bytes() == before
    assert sorted(os.listdir(tmp_path / "done")) == ["done_0.mcap", "metadata.yaml"]


def test_a_complete_bag_gets_a_missing_metadata_yaml(tmp_path):
    write_float_bag(tmp_path / "done", 6)
    expected = (tmp_path / "done" / "metadata.yaml").read_text()
    (tmp_path / "done" / "metadata.yaml").unlink()
    assert recover(tmp_path / "done").already_complete
    assert (tmp_path / "done" / "metadata.yaml").read_text() == expected


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_every_truncation_keeps_the_complete_messages(tmp_path, compression):
    source = write_float_bag(tmp_path / "source", 40, compression=compression).read_bytes()
    kept_before = 0
    for cut in [*range(0, len(source), 67), len(source) - 1]:
        bag_dir = tmp_path / f"cut{cut}"
        bag_dir.mkdir()
        (bag_dir / f"cut{cut}_0.mcap").write_bytes(source[:cut])
        report = recover(bag_dir)
        assert report.total_messages >= kept_before, f"cut at byte {cut}"
        kept_before = report.total_messages
        assert mcap_values(bag_dir / f"cut{cut}_0.mcap") == [
            float(i) for i in range(report.total_messages)
        ], f"cut at byte {cut}"
        shutil.rmtree(bag_dir)
    assert kept_before == 40  # cut before the last byte: only the summary is lost


def test_recovery_keeps_metadata_records(tmp_path):
    source = write_float_bag(tmp_path / "meta", 30)
    data = source.read_bytes()
    source.write_bytes(data[: len(data) * 3 // 4])
    recover(tmp_path / "meta")
    with open(source, "rb") as stream:
        names = [m.name for m in make_reader(stream).iter_metadata()]
    assert names[0] == "note0" and names[-1] == "rosbag2"
    assert names.count("rosbag2") == 1


def test_recover_refuses_a_file_that_is_not_mcap(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        recover(tmp_path / "junk")
    assert not (tmp_path / "junk" / "junk_0.mcap.recovering").exists()


def test_cli_prints_what_it_recovered(tmp_path, capsys):
    source = write_float_bag(tmp_path / "cli", 10)
    data = source.read_bytes()
    source.write_bytes(data[: len(data) - 300])
    assert main(["recover", str(tmp_path / "cli")]) == 0
    out = capsys.readouterr().out
    assert out == f"recovered 10 messages (/a: 5, /b: 5) into {tmp_path / 'cli'}\n"


@pytest.mark.parametrize("layout", ["missing", "no_mcap"])
def test_cli_errors_are_one_line_and_exit_2(tmp_path, capsys, layout):
    bag_dir = tmp_path / "bag"
    if layout == "no_mcap":
        bag_dir.mkdir()
    assert main(["recover", str(bag_dir)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("clutch-sim recover: error: ")
    assert str(bag_dir) in captured.err
    assert "Traceback" not in captured.err


def test_ctrl_c_in_the_middle_of_a_recovery_loses_nothing_and_says_so(tmp_path, capsys,
                                                                       monkeypatch):
    bag_dir = tmp_path / "bag"
    source = write_float_bag(bag_dir, 400)
    source.write_bytes(source.read_bytes()[:-300])  # no summary: it is rebuilt
    before = {path.name: path.read_bytes() for path in bag_dir.iterdir()}

    def ctrl_c_half_way(bar, done, total=None):  # KeyboardInterrupt, as from the terminal
        if total and done > total / 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(ProgressBar, "advance_to", ctrl_c_half_way)
    assert main(["recover", str(bag_dir)]) == 130
    assert capsys.readouterr().err == (
        f"clutch-sim recover: interrupted (Ctrl-C); nothing of {bag_dir} is lost: run the "
        "command again to recover it\n")
    assert {path.name: path.read_bytes() for path in bag_dir.iterdir()} == before
    monkeypatch.undo()
    assert main(["recover", str(bag_dir)]) == 0
    assert [value for _, _, value in read_bag(bag_dir)] == [float(i) for i in range(400)]
