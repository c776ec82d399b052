"""ROS domain ids leased for as long as a plant runs, unique across every process on the
machine (pytest-xdist workers, parallel test runs, other users), and on none that a DDS
participant of another program already uses (foreign_participants.py).

A lease is an exclusive flock on `<lock dir>/<id>.lock`, held by an open file: the kernel
drops it when the file is closed or the process dies, however it dies, so no stale lease
outlives its holder.
"""

import fcntl
import os
import tempfile
import weakref
from pathlib import Path

from msg_adapters.testing.foreign_participants import domain_in_use

# Ids 102-214 put a participant's ports (7400 + 250 id + ...) into Linux' ephemeral port range
# (32768-60999), where any outgoing connection may already hold them; 0 is everybody's
# default; 100-219 are this repository's own tests (test/support.py). 232 is the highest id
# Fast DDS can use on Linux.
DOMAIN_IDS = (*range(1, 100), *range(220, 233))
LOCK_DIR = Path(tempfile.gettempdir()) / "clutch_sim_domain_ids"


class DomainIdsExhausted(RuntimeError):
    """Every candidate id is leased by some process of this machine or used by a DDS
    participant."""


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
    """The first id of `candidates` that no other lease holds and no DDS participant on this
    machine uses, searched from an offset that depends on the process id so that parallel
    runs rarely contend for the same files. Call it before starting the lease's own
    participants: they would count as using the id."""
    _make_shared_dir(lock_dir)
    start = os.getpid() % len(candidates)
    used_ids = []
    for domain_id in candidates[start:] + candidates[:start]:
        lock_fd = _try_lock(lock_dir / f"{domain_id}.lock")
        if lock_fd is None:
            continue
        # Looked at while the lock is ours: no other lease can start a participant there.
        if domain_in_use(domain_id):
            os.close(lock_fd)
            used_ids.append(domain_id)
            continue
        return DomainLease(domain_id, lock_fd)
    raise DomainIdsExhausted(
        f"all {len(candidates)} ROS domain ids are taken: {len(used_ids)} by DDS "
        f"participants on this machine, the rest leased by running plants (lock files in "
        f"{lock_dir})")


def _try_lock(path: Path) -> int | None:
    """The open file holding an exclusive flock on `path`, or None if another holds it."""
    # Read-only is enough for flock, and works on a file another user created.
    fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o444)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def _make_shared_dir(path: Path) -> None:
    """Like /tmp: every user may create lock files in it."""
    if not path.is_dir():
        path.mkdir(parents=True, exist_ok=True)
        try:
            path.chmod(0o1777)
        except PermissionError:  # another user created it meanwhile
            pass
