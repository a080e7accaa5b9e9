"""Thrust allocation: the body wrench the controller asks for -> bounded thrusts of the layout.

Two methods (``thrusters.allocation``):

``pinv``
    The ROS anchor's (auv_controllers' thruster allocation): ``f = clip(B^+ tau, f_min, f_max)``.
    Cheap; when a thruster saturates the wrench's direction is lost and nothing is redistributed.
``constrained``
    Johansen & Fossen (2013, Sec. 2.2.2, constrained linear allocation as a QP) in its two-stage,
    lexicographic form:

    1. ``y* = B f1``, ``f1 = argmin ||W (B f - tau)||_2^2 + eps ||f||^2  s.t.  f_min <= f <= f_max``
       -- the producible wrench closest to the demand in the weighted norm. ``W =
       diag(thrusters.weight)``: weighting M and N above X, Y, Z is the attitude-first priority
       for demands the thrusters cannot meet (why: docs/thrusters.md). Only solved when stage 2
       finds ``tau`` itself unattainable; ``eps`` (1e-9 of ``|W B|^2``) makes the Hessian definite
       and moves the objective by less than 1e-7 of its value.
    2. ``f = argmin ||f||_2^2  s.t.  B f = y,  f_min <= f <= f_max`` with ``y = tau`` first, else
       ``y = y*`` -- the least thrust among the thrusts producing ``y``, exactly (equality
       constraints of an active-set solver hold to rounding).

    Unlike the one-QP form ``||W(Bf - tau)||^2 + eps ||f||^2`` alone, the two stages reproduce an
    attainable demand to rounding, not to ``O(eps)``.

Both stages are solved by DAQP (Arnström, Bemporad & Axehill 2022: a dual active-set QP solver in C
for small dense problems; ``daqp.solve``): on this problem (5 rows, <= 16 thrusters, 100 Hz) it was
the fastest and the most exact of scipy.optimize.lsq_linear, qpsolvers' daqp/quadprog/osqp and a
hand-written bounded least squares (docs/thrusters.md, "Choosing the solver").

Failed thrusters (``Allocator.plan``) are fixed at their value: their wrench is subtracted and
their columns removed, so the remaining ones re-plan around them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import daqp
import numpy as np

from auv_sync_ros.core.actuation.thrusters import DOF_ROWS
from auv_sync_ros.errors import ConfigError

if TYPE_CHECKING:
    from auv_sync_ros.core.actuation.thrusters import Failure, ThrusterLayout

METHODS = ("pinv", "constrained")

_OPTIMAL = 1  # DAQP exit flags: 1 optimal, 2 optimal with soft constraints, -1 infeasible
_EQUALITY = 5  # DAQP's constraint sense of an equality row


class Allocator:
    """Allocation for one layout, re-planned when thrusters fail.

    Parameters
    ----------
    layout : ThrusterLayout
    method : {"pinv", "constrained"}
    weight : 5 floats
        ``W`` of stage 1 (per wrench component X, Y, Z, M, N; > 0).
    """

    def __init__(
        self, layout: ThrusterLayout, method: str = "constrained", weight: Sequence[float] = (1.0,) * 5
    ):
        if method not in METHODS:
            raise ConfigError("thrusters.allocation", f"must be one of {', '.join(METHODS)}, got {method!r}")
        self.layout = layout
        self.method = method
        self.weight = np.asarray(weight, dtype=float)
        self.lo_all, self.hi_all = layout.f_min, layout.f_max
        self.plan({})

    def plan(self, fixed: Mapping[int, float]) -> None:
        """Re-plan without the thrusters in ``fixed`` (index -> the thrust they are stuck at, 0 if dead)."""
        b = self.layout.B
        n = b.shape[1]
        self.fixed = dict(fixed)
        self.free = np.array([i for i in range(n) if i not in self.fixed], dtype=int)
        fv = np.zeros(n)
        for i, v in self.fixed.items():
            fv[i] = v
        self.f_fixed = fv
        self.offset = b @ fv  # wrench of the failed thrusters
        bf = b[:, self.free]
        self.bf = bf
        self.lo, self.hi = self.lo_all[self.free], self.hi_all[self.free]
        self.pinv = np.linalg.pinv(bf) if bf.size else np.zeros((0, 5))
        nf = bf.shape[1]
        # DAQP's arrays, built once per plan (its buffers must be writable and contiguous).
        self._bf = np.ascontiguousarray(bf, dtype=float).copy()
        self._eye = np.eye(nf)
        self._zero = np.zeros(nf)
        self._sense2 = np.array([0] * nf + [_EQUALITY] * 5, dtype=np.int32)
        self._sense1 = np.zeros(nf, dtype=np.int32)
        wb = self.weight[:, None] * bf
        self._wb = wb
        h = wb.T @ wb
        self._h1 = h + 1e-9 * max(1.0, float(np.abs(h).max())) * self._eye
        self._none = np.zeros((0, nf))

    def allocate(self, tau: Sequence[float]) -> np.ndarray:
        """The thrust commands (n,) for the body wrench ``tau`` (5,): failed thrusters at their value."""
        y = np.asarray(tau, dtype=float) - self.offset
        f = self.f_fixed.copy()
        if self.free.size == 0:
            return f
        if self.method == "pinv":
            f[self.free] = np.clip(self.pinv @ y, self.lo, self.hi)
            return f
        fr = self.least_thrust(y)
        if fr is None:
            f1 = self.closest(y)
            fr = self.least_thrust(self.bf @ f1)
            if fr is None:  # y* on the boundary of the attainable set and rounding put it just outside
                fr = f1
        f[self.free] = fr
        return f

    def least_thrust(self, y: np.ndarray) -> np.ndarray | None:
        """Stage 2: ``argmin ||f||  s.t.  B_F f = y, box``, or None if no thrusts in the box give ``y``."""
        x, _, flag, _ = daqp.solve(self._eye, self._zero, self._bf, np.concatenate([self.hi, y]),
                                   np.concatenate([self.lo, y]), self._sense2)  # fmt: skip
        if flag < _OPTIMAL:
            return None
        f = np.clip(np.asarray(x, dtype=float), self.lo, self.hi)
        # DAQP accepts equalities to its primal tolerance (1e-6); a rank-deficient B_F (a lost DOF)
        # would pass a nearly attainable y, so exactness is checked here.
        if np.abs(self.bf @ f - y).max() > 1e-9 * (1.0 + float(np.abs(y).max())):
            return None
        return f

    def closest(self, y: np.ndarray) -> np.ndarray:
        """Stage 1: ``argmin ||W (B_F f - y)||^2 (+ eps ||f||^2)  s.t.  box`` (always feasible)."""
        g = -(self._wb.T @ (self.weight * y))
        x, _, flag, _ = daqp.solve(self._h1, g, self._none, self.hi, self.lo, self._sense1)
        if flag < _OPTIMAL:  # pragma: no cover - a box-constrained definite QP is always solvable
            raise ArithmeticError(f"DAQP failed on a box-constrained QP (exit flag {flag})")
        return np.clip(np.asarray(x, dtype=float), self.lo, self.hi)

    def attainable(self, tau: Sequence[float]) -> bool:
        """Whether the remaining thrusters can produce ``tau`` exactly."""
        y = np.asarray(tau, dtype=float) - self.offset
        return self.free.size > 0 and self.least_thrust(y) is not None


def axis_capacity(
    layout: ThrusterLayout, failures: Sequence[Failure] | Mapping[int, float] = (), rel: float = 1e-6
) -> np.ndarray:
    """Per wrench component i, the largest ``c >= 0`` with both ``+c e_i`` and ``-c e_i`` producible
    by the thrusters that have not failed (the attainable envelope along each axis; bisection on
    :meth:`Allocator.attainable`). 0 where the remaining thrusters cannot produce that axis at all.

    ``failures``: :class:`Failure` objects, or ``{index: thrust it is stuck at}`` as
    :meth:`Allocator.plan` takes (a stuck thrust's wrench counts: the envelope is around it)."""
    alloc = Allocator(layout)
    fixed = dict(failures) if isinstance(failures, Mapping) else {fl.index: fl.value for fl in failures}
    alloc.plan(fixed)
    top = float(np.abs(layout.B).sum(axis=1).max() * max(np.abs(layout.f_min).max(), layout.f_max.max()))
    out = np.zeros(5)
    for i in range(5):
        e = np.zeros(5)
        e[i] = 1.0

        def ok(c: float, e: np.ndarray = e) -> bool:
            return alloc.attainable(tuple(c * e)) and alloc.attainable(tuple(-c * e))

        lo_c, hi_c = 0.0, top
        if not ok(0.0):
            continue
        while hi_c - lo_c > rel * max(1.0, hi_c):
            mid = 0.5 * (lo_c + hi_c)
            lo_c, hi_c = (mid, hi_c) if ok(mid) else (lo_c, mid)
        out[i] = lo_c
    return out


def envelope_shortfall(limit: Sequence[float], envelope: Sequence[float]) -> str:
    """The axes where the controller's saturation limit (``wrench_limit``, X Y Z M N) exceeds the
    attainable envelope (:func:`axis_capacity`), e.g. ``"Y 150 > 28.6; N 30 > 20"``; '' if none."""
    rows = zip(DOF_ROWS, limit, envelope, strict=True)
    return "; ".join(f"{d} {lim:g} > {e:.4g}" for d, lim, e in rows if lim > e)
