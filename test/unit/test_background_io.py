"""A bag written on a writer thread is the same file, byte for byte, as one written inline;
the thread's errors reach the caller; a disk that cannot keep up is said, not hidden."""

import os
import subprocess
import sys
import threading

import pytest
from mcap.reader import make_reader

from clutch_sim.bag import io_lane
from clutch_sim.bag.mcap_records import ChunkedMcapWriter
from support import ROOT, child_env

MESSAGES = 30_000  # several 768 KiB chunks of 100-byte messages, and a flush in between


def write_file(path, background_io: bool, compression: str = "zstd") -> None:
    writer = ChunkedMcapWriter(path, profile="ros2", library="test", compression=compression,
                               background_io=background_io)
    schema = writer.add_schema("std_msgs/msg/String", "ros2msg", b"string data")
    channels = [writer.add_channel(f"/t{i}", "cdr", schema, {"k": str(i)}) for i in range(3)]
    writer.add_metadata("before", {"a": "1"})
    for start in range(0, MESSAGES, 1000):
        writer.write_batch((channels[i % 3], bytes([i % 251]) * 100, 1000 * i, 1000 * i + 7)
                           for i in range(start, start + 1000))
        if start == 10_000:
            writer.flush()
            writer.add_metadata("during", {"b": "2"})
    writer.finish()


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_the_writer_thread_writes_the_same_bytes(tmp_path, compression):
    inline, threaded = tmp_path / "inline.mcap", tmp_path / "threaded.mcap"
    write_file(inline, False, compression)
    write_file(threaded, True, compression)
    assert threaded.read_bytes() == inline.read_bytes()
    with open(threaded, "rb") as stream:
        reader = make_reader(stream)
        messages = list(reader.iter_messages())
        assert len(messages) == MESSAGES
        assert reader.get_summary().statistics.chunk_count > 3
    assert [m.log_time for _, _, m in messages] == [1000 * i for i in range(MESSAGES)]


def test_an_error_on_the_writer_thread_reaches_the_caller(tmp_path):
    writer = ChunkedMcapWriter(tmp_path / "f.mcap", profile="p", library="l",
                               compression="zstd", background_io=True)
    channel = writer.add_channel("/t", "cdr", 0, {})

    def full_disk(data):
        raise OSError(28, "No space left on device")

    writer._stream.write = full_disk  # what the thread calls next
    with pytest.raises(OSError, match="No space left"):
        for i in range(20_000):  # enough to hand a chunk over, then to notice
            writer.write_batch([(channel, b"x" * 100, i, i)])
    writer.abandon()


def test_a_writer_thread_that_falls_behind_says_the_disk_cannot_keep_up(monkeypatch):
    monkeypatch.setattr(io_lane, "MAX_PENDING_JOBS", 4)
    lane = io_lane.ThreadLane("test")
    release = threading.Event()
    lane.run(release.wait)  # a disk that does not answer
    with pytest.raises(io_lane.WriterBehindError, match="cannot keep up: 4 writes waiting"):
        for _ in range(10):
            lane.run(lambda: None)
    release.set()
    lane.drain()
    lane.close()


CHILD = """
import os
from clutch_sim.bag.io_lane import ThreadLane
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
except PermissionError:
    print("no SCHED_FIFO here")
    raise SystemExit(0)
policies = []
lane = ThreadLane("test")
lane.run(lambda: policies.append(os.sched_getscheduler(0)))
lane.drain()
lane.close()
print(os.sched_getscheduler(0) == os.SCHED_FIFO, policies == [os.SCHED_OTHER])
"""


def test_the_writer_thread_runs_with_normal_scheduling_beside_a_fifo_loop():
    done = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, env=child_env(), check=False)
    assert done.returncode == 0, done.stderr
    if done.stdout.strip() == "no SCHED_FIFO here":
        assert os.geteuid() != 0, "root may set SCHED_FIFO: the check must have run"
        return
    assert done.stdout.split() == ["True", "True"]
