"""The allocator node as a process: bad input at startup (exit 2, one line) and at runtime (a NaN
or oversized command refused and counted, the last valid one allocated; out_of_service)."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from auv_sync_ros.config import THRUSTERS_DIR
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from test.faults.domains import fault_domains
from test.faults.injector import dds_env
from test.faults.tap import Tap
from test.harness import wait_for

pytestmark = pytest.mark.graph

SIX = str(THRUSTERS_DIR / "paper_six.yaml")


@pytest.fixture(scope="module")
def domain() -> Iterator[int]:
    with fault_domains(1) as (d,):
        yield d


def _allocator(args: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "auv_sync_ros.nodes.allocator", "--ros-args", *args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize(
    ("body", "extra", "expect"),
    [
        ("thrusters:\n  - {name: a}\n  - {name: b, direction: [0, 1, 0]}\n", [], "rank 2"),
        ("thrusters:\n  - {name: a, min_thrust: 5.0}\n", [], "a.min_thrust: must be in [-1e+06, 0)"),
        ("thrusters:\n  - {name: a, max_thrust: 5.0, min_thrust: -1.0, deadband: 7.0}\n", [], "a.deadband"),
        (None, ["-p", "thrusters.failures:=9@1:zero"], "thrusters.failures[0].index: must be < 6"),
        (None, ["-p", "thrusters.layout:=none"], "thrusters.layout: must be a layout file"),
        (None, ["-p", "thrusters.layout:=/nonexistent.yaml"], "no such layout file"),
        (None, ["-p", "out_of_service:=1,x"], "out_of_service: must be thruster indices 0..5"),
    ],
)
def test_bad_layout_or_failure_exits_2_with_one_line(
    tmp_path: Path, domain: int, body: str | None, extra: list[str], expect: str
) -> None:
    path = SIX
    if body is not None:
        path = str(tmp_path / "bad.yaml")
        Path(path).write_text(body)
    args = ["-p", f"thrusters.layout:={path}", *extra] if not any("layout" in a for a in extra) else extra
    p = _allocator(args, dds_env(domain))
    _, err = p.communicate(timeout=60)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert p.returncode == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert expect in lines[0], lines[0]


def test_refused_commands_are_counted_and_the_last_valid_one_allocated(domain: int) -> None:
    env = dds_env(domain)
    p = _allocator(["-p", f"thrusters.layout:={SIX}"], env)
    tap = Tap(domain, capture=(T.THRUSTERS_CMD,), publish=(T.WRENCH_CMD,))
    try:
        enc = cdr.WrenchEncoder(T.FRAME_SLAVE)
        good = (30.0, 5.0, 4.0, 0.0, 3.0, 2.0)  # force x y z, torque x (0) y (M) z (N)
        assert tap.wait_matched(T.THRUSTERS_CMD, 30.0), "the allocator's thrust writer never matched"
        # A first valid command until it is allocated: then the allocator hears the tap.
        assert tap.handshake([(T.WRENCH_CMD, enc.encode(0, good))], T.THRUSTERS_CMD, timeout=30.0)
        tap.drain(quiet_s=0.5)
        handshake = len(tap.captured[T.THRUSTERS_CMD])
        tap.publish(T.WRENCH_CMD, enc.encode(10_000_000, good))
        tap.publish(T.WRENCH_CMD, enc.encode(20_000_000, (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)))
        tap.publish(T.WRENCH_CMD, enc.encode(30_000_000, (1e6, 0.0, 0.0, 0.0, 0.0, 0.0)))
        assert wait_for(lambda: len(tap.captured[T.THRUSTERS_CMD]) >= handshake + 3, 20.0)
        # At runtime: thruster 4 out of service from the next command on.
        assert tap.set_parameters("allocator", {"out_of_service": "4"}) == [(True, "")]
        assert tap.set_parameters("allocator", {"out_of_service": "7"})[0][0] is False
        tap.publish(T.WRENCH_CMD, enc.encode(40_000_000, good))
        assert wait_for(lambda: len(tap.captured[T.THRUSTERS_CMD]) >= handshake + 4, 20.0)
        rows = [cdr.decode_float64_array(d)[1] for _, d in tap.captured[T.THRUSTERS_CMD][handshake:]]
        assert [r[0] for r in rows] == [0.01, 0.02, 0.03, 0.04]
        f = np.array([r[1:] for r in rows])
        assert np.all(np.isfinite(f))
        np.testing.assert_array_equal(f[1], f[0])  # the NaN command: the last valid one allocated
        np.testing.assert_array_equal(f[2], f[0])  # beyond wrench_limit: the same
        assert f[3][4] == 0.0 and f[0][4] != 0.0
    finally:
        tap.close()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    stats = next(ln for ln in out.splitlines() + err.splitlines() if ln.startswith("auv_sync_ros.stats"))
    assert '"rejected": {"/auv_s/wrench_cmd": 2}' in stats, stats
    assert p.returncode == 0, err
