"""The allocator node as a process: bad input at startup (exit 2, one line) and at runtime (a NaN
or oversized command refused and counted, the last valid one allocated; out_of_service); a thruster
stuck at runtime (``stuck``) re-planned around from the next command, and the monitor's
``actuation`` diagnostics reporting the envelope left and WARNing when wrench_limit exceeds it."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.serialization import deserialize_message

from auv_sync_ros.config import THRUSTERS_DIR, load_layout
from auv_sync_ros.core.actuation.allocation import Allocator, axis_capacity
from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from test.faults.domains import fault_domains
from test.faults.injector import dds_env, wait_until_quiet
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
        (None, ["-p", "out_of_service:=1,x"], "out_of_service: 'x' is not a thruster of layout paper_six"),
        (None, ["-p", "stuck:=4:99"], "stuck: '4:99': thrust must be in [-45, 45] N (thruster"),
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


# Inside paper_six's envelope (X 80, Y 90, Z 80, M 48, N 83): OK until a thruster is lost.
LIMIT = [70.0, 80.0, 70.0, 40.0, 70.0]


def _actuation(tap: Tap) -> list[DiagnosticStatus]:
    """The monitor's ``actuation`` statuses captured so far, in order."""
    arrays = [deserialize_message(d, DiagnosticArray) for _, d in list(tap.captured[T.DIAGNOSTICS])]
    return [s for a in arrays for s in a.status if s.name == "monitor: actuation"]


def test_a_thruster_stuck_at_runtime_is_planned_around_and_the_monitor_warns(domain: int) -> None:
    env = dds_env(domain)
    limit = "[" + ", ".join(str(x) for x in LIMIT) + "]"
    alloc = _allocator(["-p", f"thrusters.layout:={SIX}", "-p", f"wrench_limit:={limit}"], env)
    mon = subprocess.Popen([sys.executable, "-m", "auv_sync_ros.nodes.monitor", "--ros-args", "-p",
                            f"wrench_limit:={limit}", "-p", "diagnostics_period:=0.2"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    tap = Tap(domain, capture=(T.THRUSTERS_CMD, T.THRUSTERS_ENVELOPE, T.DIAGNOSTICS), publish=(T.WRENCH_CMD,))
    enc = cdr.WrenchEncoder(T.FRAME_SLAVE)
    tau = (30.0, 5.0, 4.0, 0.0, 3.0, 2.0)  # force x y z, torque x (0) y (M) z (N): attainable
    try:
        assert tap.wait_matched(T.THRUSTERS_CMD, 30.0), "the allocator's thrust writer never matched"
        assert tap.handshake([(T.WRENCH_CMD, enc.encode(0, tau))], T.THRUSTERS_CMD, timeout=30.0)
        # The allocator sends its envelope each diagnostics period of command time (1 s): commands
        # a second apart until the monitor reports it.
        sec = 1
        while not _actuation(tap) and sec < 60:
            tap.publish(T.WRENCH_CMD, enc.encode(sec * 1_000_000_000, tau))
            sec += 1
            wait_for(lambda: bool(_actuation(tap)), 0.5)
        first = _actuation(tap)
        assert first, "the monitor never reported the thrusters' envelope"
        assert first[-1].level == DiagnosticStatus.OK, first[-1].message
        assert "failed thrusters: none" in first[-1].message

        # Bad input: one line naming the problem; nothing changes.
        bad = tap.set_parameters("allocator", {"stuck": "lat_bow:99"})
        assert bad == [(False, "stuck: 'lat_bow:99': thrust must be in [-45, 45] N (thruster lat_bow)")]
        for text in ("9:1", "lat_bow", "lat_bow:nan", "x:1"):
            ok, why = tap.set_parameters("allocator", {"stuck": text})[0]
            assert not ok and why.startswith("stuck: ") and "\n" not in why, why

        # Thruster 4 (lat_bow) stuck at 10 N: from the next command on. (The monitor's diagnostics
        # never fall quiet, so only the thrust commands are waited for.)
        wait_until_quiet(lambda: len(tap.captured[T.THRUSTERS_CMD]), 0.3, 20.0)
        n0 = len(tap.captured[T.THRUSTERS_CMD])
        # Through the CLI (ros2cli is not on PyPI): refused with one line and exit 2, then accepted.
        ctl = [sys.executable, "-m", "auv_sync_ros", "ctl", "--domain-id", str(domain), "--timeout", "20"]

        def run_ctl(*args: str) -> subprocess.CompletedProcess[str]:
            cmd = [*ctl, *args]
            return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60, check=False)

        bad_ctl = run_ctl("stuck", "lat_bow:-99")
        assert bad_ctl.returncode == 2 and bad_ctl.stderr.strip().count("\n") == 0, bad_ctl.stderr
        assert "allocator refused: stuck: 'lat_bow:-99': thrust must be in [-45, 45] N" in bad_ctl.stderr
        good = run_ctl("stuck", "lat_bow:10")
        assert good.returncode == 0, good.stderr
        assert good.stdout.startswith("allocator: stuck = 'lat_bow:10' accepted"), good.stdout
        ok, why = tap.set_parameters("allocator", {"out_of_service": "4"})[0]
        assert not ok and "failed twice" in why, why
        t_fail = sec * 1_000_000_000
        for j in range(3):
            tap.publish(T.WRENCH_CMD, enc.encode(t_fail + j * 10_000_000, tau))
        assert wait_for(lambda: len(tap.captured[T.THRUSTERS_CMD]) >= n0 + 3, 20.0)
        assert wait_for(lambda: _actuation(tap)[-1].level == DiagnosticStatus.WARN, 20.0), \
            _actuation(tap)[-1].message  # fmt: skip
        rows = [cdr.decode_float64_array(d)[1] for _, d in tap.captured[T.THRUSTERS_CMD][n0:]]
        layout = load_layout("paper_six")
        ref = Allocator(layout, "constrained", (1.0, 1.0, 1.0, 10.0, 10.0))
        ref.plan({4: 10.0})
        w = (30.0, 5.0, 4.0, 3.0, 2.0)
        for r in rows[:3]:
            f = np.array(r[1:])
            assert f[4] == 10.0  # held at its stuck thrust, not commanded
            np.testing.assert_allclose(layout.B @ f, w, atol=1e-9)  # the others make up the demand
            np.testing.assert_allclose(f, ref.allocate(w), atol=1e-12)  # = the core's plan
        warn = _actuation(tap)[-1]
        values = {kv.key: kv.value for kv in warn.values}
        lost = axis_capacity(layout, {4: 10.0})
        for d, e in zip("XYZMN", lost, strict=True):
            assert float(values[f"envelope_{d}"]) == pytest.approx(e, rel=1e-5)
        assert values["failed"] == "lat_bow at 10 N"
        # Stuck at 10 N, the bow tunnel's Y and N are a fixed offset the others must cancel before
        # giving +-c: X, Y and N fall below the limit, Z and M (the verticals) keep it.
        assert warn.message == ("wrench_limit exceeds the attainable envelope (X 70 > 24; Y 80 > 8.571; "
                                "N 70 > 6); failed thrusters: lat_bow at 10 N"), warn.message  # fmt: skip

        # Cleared at runtime: planned with every thruster again, the monitor back to OK.
        assert tap.set_parameters("allocator", {"stuck": ""}) == [(True, "")]
        tap.publish(T.WRENCH_CMD, enc.encode(t_fail + 50_000_000, tau))
        assert wait_for(lambda: _actuation(tap)[-1].level == DiagnosticStatus.OK, 20.0)
    finally:
        for p in (alloc, mon):  # first: the monitor's diagnostics would keep the tap's drain busy
            p.send_signal(signal.SIGINT)
        outs = [p.communicate(timeout=30) for p in (alloc, mon)]
        tap.close()
    assert alloc.returncode == 0 and mon.returncode == 0, outs
    assert "re-planned at t = " in outs[0][1] and "lat_bow at 10 N" in outs[0][1], outs[0][1]
    assert "wrench_limit exceeds the attainable envelope" in outs[1][1], outs[1][1]


def test_an_enu_flu_allocator_reads_and_writes_flu_and_allocates_the_same_thrusts(domain: int) -> None:
    from auv_sync_ros.ros.conversions import force_torque_to_wrench, swap_force_torque

    args = ["-p", f"thrusters.layout:={SIX}", "-p", "wrench_convention:=enu_flu",
            "-p", "wrench_frame_id:=auv_s/base_link"]  # fmt: skip
    p = _allocator(args, dds_env(domain))
    tap = Tap(domain, capture=(T.THRUSTERS_CMD, T.WRENCH_ALLOCATED), publish=(T.WRENCH_CMD,))
    try:
        frd = (30.0, 5.0, 4.0, 0.0, 3.0, 2.0)  # force x y z, torque x y z in FRD
        flu = cdr.WrenchEncoder("auv_s/base_link").encode(0, swap_force_torque(frd))
        assert tap.wait_matched(T.THRUSTERS_CMD, 30.0) and tap.wait_matched(T.WRENCH_ALLOCATED, 30.0)
        assert tap.handshake([(T.WRENCH_CMD, flu)], T.WRENCH_ALLOCATED, timeout=30.0)
        assert wait_for(lambda: bool(tap.captured[T.THRUSTERS_CMD]), 20.0)
    finally:
        tap.close()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    layout = load_layout("paper_six")
    ref = Allocator(layout, "constrained", (1.0, 1.0, 1.0, 10.0, 10.0)).allocate(force_torque_to_wrench(frd))
    f = np.array(cdr.decode_float64_array(tap.captured[T.THRUSTERS_CMD][0][1])[1][1:])
    np.testing.assert_array_equal(f, ref)  # the thrusts do not depend on the wire's convention
    _, ft = cdr.decode_wrench(tap.captured[T.WRENCH_ALLOCATED][0][1])
    np.testing.assert_allclose(force_torque_to_wrench(swap_force_torque(ft)), layout.B @ f, atol=1e-12)
    assert ft[1] == pytest.approx(-5.0) and ft[5] == pytest.approx(-2.0)  # FLU on the wire: -Y, -N
