"""The realtime controller's command pacing (ros/pacing.py): deadlines on the samples' phase, order, drop.

The pacer runs on a fake monotonic clock (its sleep advances the time), so every assertion is exact
and none depends on the machine's timing.
"""

from __future__ import annotations

import itertools
import threading
import time

import pytest

from auv_sync_ros.ros.pacing import RESYNC, CommandPacer, SampleDeadline

DT = 10_000_000  # ns of ROS time per sample
HOLD = 1_000_000


def test_deadlines_are_a_period_apart_whatever_the_hops_did() -> None:
    d = SampleDeadline(rtf=1.0, hold_ns=HOLD)
    base = 5_000_000_000
    hops = [300_000, 900_000, 450_000, 999_000, 301_000, 700_000]  # ready after t_k; the first is the least
    due = [d(k * DT, base + k * DT + h) for k, h in enumerate(hops)]
    assert due == [base + 300_000 + HOLD + k * DT for k in range(len(hops))]
    assert all(t >= base + k * DT + h for k, (t, h) in enumerate(zip(due, hops, strict=True)))


def test_the_phase_follows_rtf_and_wall_clock_stamps() -> None:
    d = SampleDeadline(rtf=2.0, hold_ns=HOLD)
    t0 = 1_766_000_000_000_000_000  # a vehicle's wall-time stamps: nothing is lost to floats
    due = [d(t0 + k * DT, 7 + k * DT // 2 + (k % 3) * 1000) for k in range(5)]
    assert [b - a for a, b in itertools.pairwise(due)] == [DT // 2] * 4


def test_a_late_sample_is_not_held_and_moves_nothing() -> None:
    d = SampleDeadline(rtf=1.0, hold_ns=HOLD)
    assert d(0, 100) == 100 + HOLD
    late = d(DT, DT + 100 + 5 * HOLD)  # a stall: ready long after its deadline
    assert late == DT + 100 + HOLD < DT + 100 + 5 * HOLD
    assert d(2 * DT, 2 * DT + 200) == 2 * DT + 100 + HOLD


def test_a_shifted_origin_is_followed_after_a_run_of_late_samples() -> None:
    """A pause shifts the clock's origin: the commands go out at once, then on the new phase."""
    d = SampleDeadline(rtf=1.0, hold_ns=HOLD)
    for k in range(4):
        d(k * DT, k * DT + 100)
    pause = 3_456_789
    after = [d(k * DT, k * DT + pause + 100 + (k % 2) * 50) for k in range(4, 20)]
    first = RESYNC - 1  # the late ones before the phase restarts: their deadlines passed, sent at once
    assert after[:first] == [k * DT + 100 + HOLD for k in range(4, 4 + first)]
    assert after[first:] == [k * DT + pause + 100 + HOLD for k in range(4 + first, 20)]


def test_a_short_stall_does_not_move_the_phase() -> None:
    d = SampleDeadline(rtf=1.0, hold_ns=HOLD)
    ready = [k * DT + (5 * HOLD if 3 <= k < 3 + RESYNC - 1 else 100) for k in range(20)]
    assert [d(k * DT, r) for k, r in enumerate(ready)] == [k * DT + 100 + HOLD for k in range(20)]


def test_bad_arguments_are_refused() -> None:
    for args in ((0.0, HOLD), (1.0, 0), (1.0, HOLD, 0)):
        with pytest.raises(ValueError):
            SampleDeadline(*args)


class FakeClock:
    """Monotonic ns; ``sleep`` advances it (and may be blocked by a test)."""

    def __init__(self) -> None:
        self.now = 0
        self.gate = threading.Event()
        self.gate.set()

    def clock(self) -> int:
        return self.now

    def sleep(self, s: float) -> None:
        assert self.gate.wait(10.0)
        self.now += round(s * 1e9)


def _until(cond, timeout: float = 10.0) -> None:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "the pacer's thread did not get there"
        time.sleep(0.001)


def test_pacer_sends_each_sample_at_its_deadline_in_order() -> None:
    fc = FakeClock()
    sent: list[tuple[int, int]] = []
    p = CommandPacer(SampleDeadline(1.0, HOLD), clock=fc.clock, sleep=fc.sleep)
    try:
        hops = [200_000, 800_000, 350_000, 3 * HOLD, 600_000]  # the fourth ready after its deadline
        for k, h in enumerate(hops):
            fc.now = k * DT + h
            p.submit(k * DT, lambda k=k: sent.append((k, fc.now)))
            _until(lambda k=k: len(sent) == k + 1)
    finally:
        p.close()
    assert [k for k, _ in sent] == list(range(5))
    on_phase = [200_000 + HOLD + k * DT for k in range(5)]
    assert [t for _, t in sent] == [*on_phase[:3], 3 * DT + 3 * HOLD, on_phase[4]]
    assert (p.sent, p.late, p.dropped) == (5, 1, 0)


def test_a_drop_sends_nothing_held_after_it() -> None:
    fc = FakeClock()
    fc.gate.clear()  # the thread sleeps towards the deadline until released
    log: list[str] = []
    p = CommandPacer(SampleDeadline(1.0, HOLD), clock=fc.clock, sleep=fc.sleep)
    try:
        p.submit(0, lambda: log.append("command 0"))
        p.drop(then=lambda: log.append("zero wrench"))
        fc.gate.set()
        fc.now = DT
        p.submit(DT, lambda: log.append("command 1"))
        _until(lambda: len(log) == 2)
    finally:
        p.close()
    assert log == ["zero wrench", "command 1"]
    assert (p.sent, p.dropped) == (1, 1)


def test_close_sends_what_is_pending() -> None:
    fc = FakeClock()
    fc.gate.clear()
    log: list[int] = []
    p = CommandPacer(SampleDeadline(1.0, HOLD), clock=fc.clock, sleep=fc.sleep)
    p.submit(0, lambda: log.append(0))
    closer = threading.Thread(target=p.close)
    closer.start()
    fc.gate.set()
    closer.join(5.0)
    assert log == [0] and p.sent == 1
