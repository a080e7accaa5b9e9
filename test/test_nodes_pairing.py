"""StampPairer: the controller's and the monitor's pairing of the two odometry streams by stamp."""

from __future__ import annotations

import random

from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.pairing import StampPairer

M, S = T.ODOM_MASTER, T.ODOM_SLAVE


def _x(topic: str, k: int) -> tuple[float, ...]:
    return (1.0 if topic == M else 2.0, float(k))


def test_master_ahead_pairs_every_step_in_order() -> None:
    """Lockstep: the master runs a window ahead; each slave state completes exactly its step."""
    p = StampPairer(window=21)  # t_k .. t_k+20: the lockstep window of 20 and the state at t_k
    for k in range(21):
        assert p.add(M, k, _x(M, k)) is None
    for k in range(21):
        assert p.add(S, k, _x(S, k)) == (_x(M, k), _x(S, k))
        assert len(p.pending[M]) == 20 - k  # the master states still ahead of the slave
        assert p.pending[S] == {}


def test_random_interleaving_pairs_each_stamp_once_with_the_right_roles() -> None:
    """Whatever the arrival order of the two in-order streams, every stamp pairs once, as (master, slave)."""
    rng = random.Random(7)
    n = 500
    for _ in range(20):
        p = StampPairer(window=n)
        queues = {M: list(range(n)), S: list(range(n))}
        pairs = []
        while queues[M] or queues[S]:
            topic = rng.choice([t for t in (M, S) if queues[t]])
            k = queues[topic].pop(0)
            got = p.add(topic, k, _x(topic, k))
            if got is not None:
                pairs.append((k, got))
        assert [k for k, _ in pairs] == list(range(n))
        assert all(got == (_x(M, k), _x(S, k)) for k, got in pairs)
        assert p.pending == {M: {}, S: {}}


def test_completed_pair_discards_older_unpaired_states() -> None:
    """A state whose partner never came is dropped once a later stamp pairs (it can no longer pair)."""
    p = StampPairer(window=10)
    p.add(M, 1, _x(M, 1))
    p.add(M, 2, _x(M, 2))
    p.add(M, 3, _x(M, 3))
    assert p.add(S, 2, _x(S, 2)) == (_x(M, 2), _x(S, 2))
    assert list(p.pending[M]) == [3]


def test_window_bounds_one_stream_running_alone() -> None:
    """With the other stream silent, only the newest ``window`` states are kept."""
    p = StampPairer(window=5)
    for k in range(100):
        p.add(S, k, _x(S, k))
    assert sorted(p.pending[S]) == list(range(95, 100))
    assert p.add(M, 97, _x(M, 97)) == (_x(M, 97), _x(S, 97))
    assert list(p.pending[S]) == [98, 99]
