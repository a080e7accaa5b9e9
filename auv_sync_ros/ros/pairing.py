"""Pairing of the master's and the slave's states by stamp (controller and monitor)."""

from __future__ import annotations

from auv_sync_ros.interface import topics as T

State = tuple[float, ...]


class StampPairer:
    """Keeps each odometry stream's unpaired states until the other stream's state of equal stamp.

    Parameters
    ----------
    window : int
        Unpaired states kept per stream; beyond it the oldest is dropped (it can no longer pair:
        its partner would have arrived). In lockstep the master runs up to ``lockstep_window``
        samples ahead of the slave, so ``window`` must be at least that.
    """

    def __init__(self, window: int) -> None:
        self.window = window
        self.pending: dict[str, dict[int, State]] = {T.ODOM_MASTER: {}, T.ODOM_SLAVE: {}}

    def add(self, topic: str, ns: int, x: State) -> tuple[State, State] | None:
        """Add ``topic``'s state stamped ``ns``; return ``(x_master, x_slave)`` once both are in.

        A completed pair discards every state stamped at or before ``ns`` on both streams (older
        states can no longer pair: the step at ``ns`` is the latest).
        """
        master = topic == T.ODOM_MASTER
        mine = self.pending[topic]
        other = self.pending[T.ODOM_SLAVE if master else T.ODOM_MASTER]
        partner = other.get(ns)
        if partner is None:
            mine[ns] = x
            if len(mine) > self.window:
                del mine[min(mine)]
            return None
        _drop_through(mine, ns)
        _drop_through(other, ns)
        return (x, partner) if master else (partner, x)


def _drop_through(d: dict[int, State], ns: int) -> None:
    # DDS keeps each writer's samples in order, so the stamps are in insertion order: popping from
    # the front costs only what it removes (a lagging reader may hold thousands of states).
    while d:
        first = next(iter(d))
        if first > ns:
            return
        del d[first]
