"""Thruster dynamics and failures over one sample, and the actuation chain of AUV-S.

Each thruster follows its command ``c`` (after the deadband) with a first-order lag of time
constant ``T``, integrated exactly under the held command, as ``core.conditions.lag_step`` does
for the body-wrench lag: ``f[k+1] = c + (f[k] - c) e``, mean over the sample
``c + (f[k] - c) F`` with ``e = exp(-dt/T)``, ``F = T/dt (1 - e)``. A command in the limits
gives an output in the limits (a convex combination), so no rate limit beyond the lag is
needed. The plant holds the wrench ``B f_mean`` over the sample (zero-order hold of the mean).

Failures (``thrusters.failures``): from the first sample ``k_f`` with ``t_k >= time`` the
thruster's output is 0 (``zero``) or ``value`` (``stuck``) whatever it is commanded; the
allocator learns of it one sample later (``k_f + 1``: a detection delay of one sample, as a
fault monitor comparing command and output would have) and re-plans without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from auv_sync_ros.core.actuation.allocation import Allocator, axis_capacity
from auv_sync_ros.core.actuation.thrusters import Failure, ThrusterLayout, Thrusters
from auv_sync_ros.core.vehicle import Vec5


def failure_sample(fl: Failure, dt: float) -> int:
    """The first sample k with ``k dt >= fl.time`` (to rounding: 50.0 s at 0.01 s is k = 5000)."""
    return max(0, math.ceil(fl.time / dt - 1e-9))


class ThrusterDynamics:
    """The thrusters of one layout as the plant sees them: lag, deadband, failures.

    Call :meth:`step` once per sample, in order (it keeps the thrust state).
    """

    def __init__(self, layout: ThrusterLayout, failures: Sequence[Failure], dt: float) -> None:
        self.layout = layout
        self.dt = dt
        tc = [t.time_constant for t in layout.thrusters]
        self.e = [math.exp(-dt / T) if T > 0 else 0.0 for T in tc]
        self.f = [T / dt * (1.0 - math.exp(-dt / T)) if T > 0 else 0.0 for T in tc]
        self.deadband = [t.deadband for t in layout.thrusters]
        self.lo, self.hi = layout.f_min.tolist(), layout.f_max.tolist()
        self.failures = [(failure_sample(fl, dt), fl.index, fl.value) for fl in failures]
        self.thrust = [0.0] * layout.n
        self.k = 0

    def failed_at(self, k: int) -> dict[int, float]:
        """The thrusters failed at sample k: index -> their output."""
        return {i: v for kf, i, v in self.failures if k >= kf}

    def step(self, k: int, cmd: Sequence[float]) -> list[float]:
        """The mean thrust of each thruster over ``[t_k, t_k+1)`` under the command ``cmd`` (N)."""
        if k != self.k:
            raise ValueError(f"thrusters stepped at k = {k}, expected {self.k}")
        self.k += 1
        dead = self.failed_at(k)
        mean = []
        for i, (u, a, e, f, d, lo, hi) in enumerate(
            zip(cmd, self.thrust, self.e, self.f, self.deadband, self.lo, self.hi, strict=True)
        ):
            if i in dead:
                self.thrust[i] = dead[i]
                mean.append(dead[i])
                continue
            c = min(max(u, lo), hi)
            if abs(c) < d:
                c = 0.0
            mean.append(c + (a - c) * f)
            self.thrust[i] = c + (a - c) * e
        return mean

    def wrench(self, thrust: Sequence[float]) -> Vec5:
        """``B f``: the body wrench of the thrusts (X, Y, Z, M, N)."""
        w = self.layout.B @ np.asarray(thrust, dtype=float)
        return (float(w[0]), float(w[1]), float(w[2]), float(w[3]), float(w[4]))


class FaultTolerantAllocation:
    """The :class:`Allocator` re-planned as failures become known -- the one mechanism of
    :class:`Actuation` (offline) and of the allocator node (in the graph).

    Known at sample k: every scheduled failure from the sample after it hits the plant
    (``k >= k_f + 1``), and the runtime ones (:attr:`runtime`, ``{index: thrust held}``: thrusters
    an operator or a fault monitor declares out of service or stuck; a scheduled failure of the
    same thruster takes precedence, it is what the plant does). A failed thruster is fixed at its
    thrust: the allocation subtracts its wrench and re-plans with the others' freedom only.
    """

    def __init__(self, layout: ThrusterLayout, method: str, weight: Sequence[float],
                 failures: Sequence[Failure], dt: float) -> None:  # fmt: skip
        self.layout = layout
        self.allocator = Allocator(layout, method, weight)
        self.schedule = [(failure_sample(fl, dt), fl.index, fl.value) for fl in failures]
        self.runtime: dict[int, float] = {}
        self.known: dict[int, float] = {}
        self._envelopes: dict[tuple[tuple[int, float], ...], np.ndarray] = {}

    def known_at(self, k: int) -> dict[int, float]:
        """The failed thrusters the allocation knows at sample k: index -> their thrust (N)."""
        known = {i: v for kf, i, v in self.schedule if k >= kf + 1}
        known.update({i: v for i, v in self.runtime.items() if i not in known})
        return known

    def allocate(self, k: int, tau: Sequence[float]) -> tuple[np.ndarray, bool]:
        """``(commands (n,), re-planned)`` for the wrench ``tau`` of sample k."""
        known = self.known_at(k)
        changed = known != self.known
        if changed:
            self.allocator.plan(known)
            self.known = known
        return self.allocator.allocate(tau), changed

    @property
    def envelope(self) -> np.ndarray:
        """The attainable envelope per axis X, Y, Z, M, N (:func:`axis_capacity`) with the known
        failures (computed once per set of failures)."""
        key = tuple(sorted(self.known.items()))
        if key not in self._envelopes:
            self._envelopes[key] = axis_capacity(self.layout, self.known)
        return self._envelopes[key]


class Actuation:
    """AUV-S's actuation chain in :func:`~auv_sync_ros.core.sim.simulate`: the controller's wrench
    -> :class:`FaultTolerantAllocation` (re-planned from the sample after a failure)
    -> :class:`ThrusterDynamics` -> the wrench the plant applies. The allocator node and the plant
    node split the same two objects between them."""

    def __init__(self, cfg: Thrusters, dt: float) -> None:
        layout = cfg.resolved()
        failures = cfg.failure_list
        self.allocation = FaultTolerantAllocation(layout, cfg.allocation, cfg.weight, failures, dt)
        self.dynamics = ThrusterDynamics(layout, failures, dt)

    def step(self, k: int, wrench: Sequence[float]) -> tuple[np.ndarray, list[float], Vec5]:
        """``(commands, mean thrusts, produced wrench)`` of sample k for the controller's ``wrench``."""
        cmd, _ = self.allocation.allocate(k, wrench)
        thrust = self.dynamics.step(k, cmd.tolist())
        return cmd, thrust, self.dynamics.wrench(thrust)
