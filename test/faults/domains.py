"""ROS_DOMAIN_IDs of the fault tests: 80-99, each held with the launcher's own lease.

:class:`auv_sync_ros.ros.dds.DomainLease` takes a lock file per domain, so a launcher picking a
domain by itself never lands on one a fault test is using, and two fault-test runs never share one.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from auv_sync_ros.ros import dds

FAULT_DOMAINS = range(80, 100)


@contextmanager
def fault_domains(n: int = 1) -> Iterator[list[int]]:
    """Hold ``n`` free domains of :data:`FAULT_DOMAINS` for the duration of the block."""
    leases: list[dds.DomainLease] = []
    try:
        for _ in range(n):
            leases.append(dds.DomainLease(candidates=FAULT_DOMAINS))
        yield [lease.domain_id for lease in leases]
    finally:
        for lease in leases:
            lease.release()
