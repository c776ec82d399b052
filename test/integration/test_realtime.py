"""The process settings of a realtime node take effect (in a child, to keep pytest's own)."""

import subprocess
import sys

import pytest

from support import ROOT, child_env

pytestmark = pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark

CHILD = """
import ctypes
from msg_adapters.scheduling import keep_heap_resident, set_timer_slack
libc = ctypes.CDLL(None)
PR_GET_TIMERSLACK = 30
assert set_timer_slack(1)
print(libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0))
print(keep_heap_resident())
# A 4 MiB block now comes from the heap (brk), not from its own mmap: the heap grows by it.
libc.sbrk.restype = ctypes.c_void_p
before = libc.sbrk(0)
block = bytearray(4 * 1024 * 1024)
print(libc.sbrk(0) - before >= len(block))
"""


def test_timer_slack_and_resident_heap_take_effect():
    done = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, check=False, env=child_env())
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["1", "True", "True"]
