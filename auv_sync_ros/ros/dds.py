"""DDS isolation: the loopback-only environment every graph runs in, and free domain IDs.

A graph gets ``FASTDDS_DEFAULT_PROFILES_FILE`` (and ``FASTRTPS_DEFAULT_PROFILES_FILE``) pointing at
the shipped ``fastdds_loopback.xml`` (UDPv4 restricted to 127.0.0.1 plus shared memory, unicast
discovery to 127.0.0.1, no multicast), ``ROS_AUTOMATIC_DISCOVERY_RANGE`` = :data:`LOOPBACK_RANGE`
and a ``ROS_DOMAIN_ID`` no other graph on this machine holds (an ``flock`` on a file under the
temp directory; the lock dies with the process that holds it, so a crash never leaks a domain).
Standard library only: the launcher imports this before any rclpy process exists.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

from auv_sync_ros.errors import GraphError

PROFILE_NAME = "fastdds_loopback.xml"
PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
"""Both names of the profile variable. The Fast DDS 2.14 of the Jazzy wheels reads only
``FASTRTPS_DEFAULT_PROFILES_FILE`` (measured with ``ss -uanp``: with only ``FASTDDS_...`` set, the
participant binds 0.0.0.0 and the LAN address; with ``FASTRTPS_...`` its discovery and data sockets
bind 127.0.0.1). Fast DDS 3 reads ``FASTDDS_...``; setting both is right for either."""
LOOPBACK_RANGE = "SYSTEM_DEFAULT"
"""Discovery range of loopback graphs: leave the transports to the profile.

``LOCALHOST`` would be the obvious value, but rmw_fastrtps 8.4 (Jazzy) answers it by disabling the
profile's transport list and adding SHM plus a UDPv4 transport with *no* interface whitelist
(rmw_fastrtps_shared_cpp, participant.cpp, case RMW_AUTOMATIC_DISCOVERY_RANGE_LOCALHOST), so every
process binds 0.0.0.0 and the LAN address next to 127.0.0.1 (measured with ``ss -uanp``, even with
the profile's explicit 127.0.0.1 locators). ``SYSTEM_DEFAULT`` makes the rmw keep its hands off and
the profile then does what LOCALHOST means: unicast discovery to 127.0.0.1 over 32 participant
ports, no multicast, sockets on 127.0.0.1 only (``test/test_dds_loopback.py`` checks every graph
process)."""
DOMAIN_RANGE = range(10, 101)
"""Domain IDs the launcher hands out when none is given (all valid with the default port mapping)."""


def profile_path() -> Path:
    """Path of ``fastdds_loopback.xml``: the repository's ``config/`` or the installed share directory."""
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / "config" / PROFILE_NAME]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("auv_sync_ros")) / "config" / PROFILE_NAME)
    except Exception:  # not installed in an ament index (plain pip/editable install)
        pass
    # colcon install layout: <install>/auv_sync_ros/lib/python3.X/site-packages/auv_sync_ros/ros/dds.py
    if len(here.parents) > 5:
        candidates.append(here.parents[5] / "share" / "auv_sync_ros" / "config" / PROFILE_NAME)
    for c in candidates:
        if c.is_file():
            return c
    raise GraphError(f"cannot find {PROFILE_NAME} (looked in: {', '.join(str(c) for c in candidates)})")


def graph_env(domain_id: int, *, network: bool = False, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for every process of one graph.

    Parameters
    ----------
    domain_id : int
        ROS_DOMAIN_ID of the graph.
    network : bool
        Opt out of the loopback restriction (discovery on the LAN, default Fast DDS transports).
    base : dict, optional
        Environment to start from (default: ``os.environ``).
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    # Children print their stats line at shutdown; unbuffered so nothing is lost on SIGINT.
    env["PYTHONUNBUFFERED"] = "1"
    if network:
        for var in PROFILE_VARS:
            env.pop(var, None)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    else:
        for var in PROFILE_VARS:
            env[var] = str(profile_path())
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = LOOPBACK_RANGE
        env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    # numpy's OpenBLAS starts a worker thread per core at import, and they spin: ~0.07 CPU-s per
    # node process, a sixth of a short lockstep graph's CPU (issue 24). A node's matrices are
    # 10 x 10 at most, below OpenBLAS' threading threshold, so one thread computes the same.
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


class DomainLease:
    """Hold a ROS_DOMAIN_ID for this process (an exclusive ``flock`` under the temp directory).

    Parameters
    ----------
    domain_id : int or None
        The domain to take; ``None`` takes the first free one of :data:`DOMAIN_RANGE`.
        An explicit ID is taken even if another graph holds it (the user asked for it), but the
        lock is still held so the automatic choice of other launchers avoids it.
    """

    def __init__(self, domain_id: int | None = None, candidates: range = DOMAIN_RANGE) -> None:
        self._file: IO[str] | None = None
        lock_dir = Path(tempfile.gettempdir()) / "auv_sync_ros-domains"
        lock_dir.mkdir(exist_ok=True)
        if domain_id is not None:
            if not 0 <= domain_id <= 232:
                raise GraphError(f"--domain-id: must be in [0, 232], got {domain_id}")
            self.domain_id = domain_id
            self._file = self._try_lock(lock_dir, domain_id)
            return
        for d in candidates:
            f = self._try_lock(lock_dir, d)
            if f is not None:
                self.domain_id = d
                self._file = f
                return
        raise GraphError(f"no free ROS_DOMAIN_ID in {candidates.start}..{candidates.stop - 1}")

    @staticmethod
    def _try_lock(lock_dir: Path, d: int) -> IO[str] | None:
        f = open(lock_dir / f"domain-{d}.lock", "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            return None
        return f

    def release(self) -> None:
        """Give the domain back."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
