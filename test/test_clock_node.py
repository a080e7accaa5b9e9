"""The lockstep clock's logic in the test process (one node, no graph behind it): t_0 is sent again
while no progress comes back, and only then (``nodes/clock.py``, ``RESEND_T0_S``)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from auv_sync_ros.interface import cdr
from auv_sync_ros.interface import topics as T
from auv_sync_ros.nodes import clock as clock_mod
from test.faults.injector import prepare_process_env


@pytest.mark.graph
def test_lockstep_clock_resends_t0_until_the_loop_answers(
    domain: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    prepare_process_env()
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    args = ["--ros-args", "-p", "mode:=lockstep", "-p", "duration:=1.0", "-p", "paused:=true"]
    rclpy.init(context=ctx, domain_id=domain, args=args)
    try:
        sent: list[int] = []
        now = [1000.0]
        # The clock module's wall clock only (not the process's: xdist's threads keep theirs).
        monkeypatch.setattr(clock_mod, "time", SimpleNamespace(monotonic=lambda: now[0]))
        node = clock_mod.ClockNode(context=ctx)
        monkeypatch.setattr(node.pub, "publish", lambda data: sent.append(cdr.stamp_ns(data)))
        node._set_paused(False)  # what the launcher's unpause does: t_0 out
        assert sent == [0]
        now[0] += 0.5 * clock_mod.RESEND_T0_S
        node._on_lockstep_timer()
        assert sent == [0]  # not yet
        for _ in range(2):
            now[0] += clock_mod.RESEND_T0_S + 0.01
            node._on_lockstep_timer()
        assert sent == [0, 0, 0] and node.stats.extra["t0_resent"] == 2
        assert node.stats.published[T.CLOCK] == 3 and node.finished is None
        # The loop answers for t_0 and t_1: the clock moves on, and never resends again.
        node._on_progress(cdr.encode_clock(node.dt_ns))
        assert node.k == 1
        now[0] += 10 * clock_mod.RESEND_T0_S
        node._on_lockstep_timer()
        assert sent[3:] == [] or all(ns > 0 for ns in sent[3:])
        assert node.stats.extra["t0_resent"] == 2
        node.node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
