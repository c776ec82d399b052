"""ROS domain ids leased for as long as a plant runs, unique across every process on the
machine (pytest-xdist workers, parallel test runs, other users).

A lease is an exclusive flock on `<lock dir>/<id>.lock`, held by an open file: the kernel
drops it when the file is closed or the process dies, however it dies, so no stale lease
outlives its holder.
"""

import fcntl
import os
import tempfile
import weakref
from pathlib import Path

# Ids 102-214 put a participant's ports (7400 + 250 id + ...) into Linux' ephemeral port range
# (32768-60999), where any outgoing connection may already hold them; 0 is everybody's
# default; 100-219 are this repository's own tests (test/support.py). 232 is the highest id
# Fast DDS can use on Linux.
DOMAIN_IDS = (*range(1, 100), *range(220, 233))
LOCK_DIR = Path(tempfile.gettempdir()) / "clutch_sim_domain_ids"


class DomainIdsExhausted(RuntimeError):
    """Every candidate id is leased by some process of this machine."""


class DomainLease:
    """One leased id; `release()` (or the process ending) frees it."""

    def __init__(self, domain_id: int, lock_fd: int):
        self.domain_id = domain_id
        # Closing the file drops the flock: at release(), or when the lease is collected.
        self._release = weakref.finalize(self, os.close, lock_fd)

    def release(self) -> None:
        self._release()  # once only

    def __repr__(self) -> str:
        return f"DomainLease({self.domain_id})"


def lease_domain_id(candidates: tuple[int, ...] = DOMAIN_IDS,
                    lock_dir: Path = LOCK_DIR) -> DomainLease:
    """The first free id of `candidates`, searched from an offset that depends on the
    process id so that parallel runs rarely contend for the same files."""
    _make_shared_dir(lock_dir)
    start = os.getpid() % len(candidates)
    for domain_id in candidates[start:] + candidates[:start]:
        # Read-only is enough for flock, and works on a file another user created.
        fd = os.open(lock_dir / f"{domain_id}.lock", os.O_RDONLY | os.O_CREAT, 0o444)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return DomainLease(domain_id, fd)
    raise DomainIdsExhausted(f"all {len(candidates)} ROS domain ids are leased by running "
                             f"plants (lock files in {lock_dir})")


def _make_shared_dir(path: Path) -> None:
    """Like /tmp: every user may create lock files in it."""
    if not path.is_dir():
        path.mkdir(parents=True, exist_ok=True)
        try:
            path.chmod(0o1777)
        except PermissionError:  # another user created it meanwhile
            pass
