"""ROS_DOMAIN_IDs of the fault tests: 80-99, each held with the launcher's own lock files.

The lock lives in the directory :class:`auv_sync_ros.ros.dds.DomainLease` uses, so a launcher
picking a domain by itself never lands on one a fault test is using, and two fault-test runs
never share one.
"""

from __future__ import annotations

import fcntl
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

FAULT_DOMAINS = range(80, 100)


def _lock(d: int) -> IO[str] | None:
    lock_dir = Path(tempfile.gettempdir()) / "auv_sync_ros-domains"
    lock_dir.mkdir(exist_ok=True)
    f = open(lock_dir / f"domain-{d}.lock", "a")  # held while the test runs
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    return f


@contextmanager
def fault_domains(n: int = 1) -> Iterator[list[int]]:
    """Hold ``n`` free domains of :data:`FAULT_DOMAINS` for the duration of the block."""
    held: list[tuple[int, IO[str]]] = []
    try:
        for d in FAULT_DOMAINS:
            if len(held) == n:
                break
            f = _lock(d)
            if f is not None:
                held.append((d, f))
        if len(held) < n:
            span = f"{FAULT_DOMAINS.start}..{FAULT_DOMAINS.stop - 1}"
            raise RuntimeError(f"fewer than {n} free ROS domains in {span}")
        yield [d for d, _ in held]
    finally:
        for _, f in held:
            f.close()
