"""Process settings that make a 1 kHz Python loop regular on Linux (bench/studies/timing_study.py
measured them): 1 ns timer slack, a heap that keeps its pages and, where allowed,
SCHED_FIFO for the loop thread."""

import ctypes
import os

_PR_SET_TIMERSLACK = 29
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_MAX_BYTES = 32 * 1024 * 1024  # glibc's ceiling on 64-bit


def set_timer_slack(slack_ns: int) -> bool:
    """Set the calling thread's timer slack (ns) via prctl; threads created later inherit it,
    so call it before rclpy.init. Linux' default of 50 µs lets every timed wait (sleeps, the
    executor's condition-variable timeouts) wake up to 50 µs late. `slack_ns <= 0` leaves
    the default. Returns whether the slack was changed."""
    if slack_ns <= 0:
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, int(slack_ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def keep_heap_resident() -> bool:
    """Tell glibc's malloc to serve blocks up to 32 MiB from the heap and never give freed
    memory back to the kernel, so buffers that come and go (a bag's chunks) reuse pages that
    are already mapped. Otherwise each one is a fresh mmap whose first touch faults every
    page in, which on this VM made growing a 768 KiB buffer take 0.5 ms instead of 0.1 ms.
    Returns whether both settings took (False off glibc)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return (libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX_BYTES) == 1
                and libc.mallopt(_M_TRIM_THRESHOLD, 1 << 30) == 1)
    except (OSError, AttributeError):
        return False


def set_fifo_priority(priority: int) -> bool:
    """Switch the calling thread to SCHED_FIFO at `priority` 1..99 (needs root or
    CAP_SYS_NICE); `priority <= 0` leaves the policy. Returns whether it changed."""
    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return True
    except (OSError, AttributeError):
        return False
