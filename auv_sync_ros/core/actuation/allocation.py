"""Thrust allocation: the body wrench the controller asks for -> bounded thrusts of the layout.

Two methods (``thrusters.allocation``):

``pinv``
    The ROS anchor's (auv_controllers' thruster allocation): ``f = clip(B^+ tau, f_min, f_max)``.
    Cheap; when a thruster saturates the wrench's direction is lost and nothing is redistributed.
``constrained``
    Johansen & Fossen (2013, Sec. 2.2.2, "a constrained linear allocation problem as a QP") in
    its two-stage, lexicographic form:

    1. ``y* = B f1``, ``f1 = argmin ||W (B f - tau)||_2  s.t.  f_min <= f <= f_max`` -- the
       producible wrench closest to the demand in the weighted norm (``y* = tau`` whenever the
       demand is attainable). ``W = diag(thrusters.weight)``; weighting M and N above X, Y, Z
       is the attitude-first priority for demands the thrusters cannot meet (why: docs/thrusters.md).
    2. ``f = argmin ||f||_2  s.t.  B f = y*,  f_min <= f <= f_max`` -- the least thrust among the
       thrusts producing ``y*`` (``y*`` is unique: the objective is strictly convex in ``B f``).

    Unlike the one-QP form ``||W(Bf - tau)||^2 + eps ||f||^2`` the two stages reproduce an
    attainable demand exactly (to rounding, not to ``O(eps)``).

The solvers are written here, for a problem of 5 rows and <= 16 columns solved at 100 Hz: stage 1
is a bounded-variable least squares (an active set in the manner of Stark & Parker 1995), stage 2
is a least-distance problem in the null space of B (``f = B^+ y* + N z``: ``min ||z||`` subject to
the box; closed form when the null space is a line, otherwise Lawson & Hanson's LDP through the
same active set as a non-negative least squares). docs/thrusters.md compares them with
scipy.optimize.lsq_linear and the qpsolvers backends (daqp, quadprog, osqp) on this problem.

Failed thrusters (``Allocator.plan``) are fixed at their value: their wrench is subtracted and
their columns removed, so the remaining ones re-plan around them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from auv_sync_ros.errors import ConfigError

if TYPE_CHECKING:
    from auv_sync_ros.core.actuation.thrusters import Failure, ThrusterLayout

METHODS = ("pinv", "constrained")

_MAX_ITER = 100


class AllocationError(ArithmeticError):
    """The active set did not converge (it never has on a layout of this package; kept as a guard)."""


def bvls(
    a: np.ndarray,
    b: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x0: np.ndarray | None = None,
    cache: dict[bytes, np.ndarray] | None = None,
) -> np.ndarray:
    """``argmin ||a x - b||_2  s.t.  lo <= x <= hi`` (bounds may be infinite; ``a`` may be rank-deficient).

    A primal active set: the free variables take the least-squares (minimum-norm) solution with
    the bound ones fixed; a step that would leave the box stops at the first bound, which joins
    the bound set; a bound variable whose gradient points into the box is freed. Stops when the
    KKT conditions hold to a tolerance relative to ``|a| |b|``.

    Parameters
    ----------
    a : (m, n) array
    b : (m,) array
    lo, hi : (n,) arrays, ``lo <= hi``
    x0 : (n,) array, optional
        A start, projected onto the box (default: the projection of 0).
    cache : dict, optional
        Pseudo-inverses of ``a``'s column subsets by free set, kept between calls with the same
        ``a`` (an allocator's): a free set's least squares is then one product (at most 2^n of them).
    """
    n = a.shape[1]
    x = np.clip(np.zeros(n) if x0 is None else x0, lo, hi)
    free = np.zeros(n, bool)
    tol = 1e-11 * (1.0 + float(np.abs(a).max()) * (1.0 + float(np.abs(b).max()) + float(np.abs(a @ x).max())))
    for _ in range(_MAX_ITER):
        w = a.T @ (b - a @ x)  # minus the gradient
        at_lo, at_hi = (~free) & (x <= lo), (~free) & (x >= hi)
        want = np.where(at_lo & (w > tol), w, 0.0) + np.where(at_hi & (w < -tol), -w, 0.0)
        # A bound variable strictly inside its bounds (start) is free as well.
        inside = (~free) & ~at_lo & ~at_hi
        if inside.any():
            free |= inside
        elif want.max(initial=0.0) <= 0.0:
            if _free_optimal(a, b, x, free, tol):
                return x
        else:
            free[int(np.argmax(want))] = True
        for _ in range(_MAX_ITER):
            idx = np.flatnonzero(free)
            if idx.size == 0:
                break
            rhs = b - a[:, ~free] @ x[~free]
            if cache is None:
                z = np.linalg.lstsq(a[:, idx], rhs, rcond=None)[0]
            else:
                key = free.tobytes()
                p = cache.get(key)
                if p is None:
                    p = cache[key] = np.linalg.pinv(a[:, idx])
                z = p @ rhs
            lo_f, hi_f = lo[idx], hi[idx]
            if np.all(z >= lo_f) and np.all(z <= hi_f):
                x[idx] = z
                break
            d = z - x[idx]
            with np.errstate(divide="ignore", invalid="ignore"):
                steps = np.where(d > 0, (hi_f - x[idx]) / d, np.where(d < 0, (lo_f - x[idx]) / d, np.inf))
            j = int(np.argmin(steps))
            alpha = float(np.clip(steps[j], 0.0, 1.0))
            x[idx] = np.clip(x[idx] + alpha * d, lo_f, hi_f)
            x[idx[j]] = hi_f[j] if d[j] > 0 else lo_f[j]
            hit = (x[idx] <= lo_f) | (x[idx] >= hi_f)
            hit[j] = True
            free[idx[hit]] = False
    raise AllocationError("bounded least squares did not converge")


def _free_optimal(a: np.ndarray, b: np.ndarray, x: np.ndarray, free: np.ndarray, tol: float) -> bool:
    w = a[:, free].T @ (b - a @ x) if free.any() else np.zeros(0)
    return bool(np.all(np.abs(w) <= tol))


def nnls(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``argmin ||a x - b||  s.t.  x >= 0`` (:func:`bvls` with the bounds 0 and +inf)."""
    n = a.shape[1]
    return bvls(a, b, np.zeros(n), np.full(n, np.inf), np.zeros(n))


def ldp(g: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """``argmin ||z||  s.t.  g z >= h`` (Lawson & Hanson 1974, ch. 23), or None if infeasible.

    Through the NNLS ``min ||E u - e||, u >= 0`` with ``E = [g^T; h^T]``, ``e = (0, .., 0, 1)``:
    the residual ``r = E u - e`` is zero iff the constraints are inconsistent, else ``z = -r[:k] / r[k]``.
    """
    k = g.shape[1]
    e_mat = np.vstack([g.T, h[None, :]])
    rhs = np.zeros(k + 1)
    rhs[k] = 1.0
    u = nnls(e_mat, rhs)
    r = e_mat @ u - rhs
    if abs(r[k]) < 1e-12:
        return None
    return np.asarray(-r[:k] / r[k])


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
        self.wb = self.weight[:, None] * bf
        self._cache: dict[bytes, np.ndarray] = {}
        # Range and null space of B_F from its SVD.
        if bf.size:
            _, s, vt = np.linalg.svd(bf)
            tol = 1e-9 * max(1.0, float(s.max(initial=0.0)))
            r = int(np.count_nonzero(s > tol))
        else:
            vt, r = np.zeros((0, 0)), 0
        self.rank = r
        self.null = vt[r:].T  # (n_free, n_free - r)
        self.pinv_rows = self.pinv.tolist()
        self.null_list = self.null[:, 0].tolist() if self.null.shape[1] == 1 else []
        self.lo_list, self.hi_list = self.lo.tolist(), self.hi.tolist()

    def allocate(self, tau: Sequence[float]) -> np.ndarray:
        """The thrust commands (n,) for the body wrench ``tau`` (5,): failed thrusters at their value."""
        y = np.asarray(tau, dtype=float) - self.offset
        f = self.f_fixed.copy()
        if self.free.size == 0:
            return f
        if self.method == "pinv":
            f[self.free] = np.clip(self.pinv @ y, self.lo, self.hi)
            return f
        fr = self.least_thrust(y) if self.rank == 5 else None
        if fr is None:
            f1 = bvls(self.wb, self.weight * y, self.lo, self.hi, self.pinv @ y, self._cache)
            fr = self.least_thrust(self.bf @ f1)
            if fr is None:  # y* = B f1 lies on the box's boundary and rounding put it just outside
                fr = f1
        f[self.free] = fr
        return f

    def least_thrust(self, y: np.ndarray) -> np.ndarray | None:
        """Stage 2: ``argmin ||f||  s.t.  B_F f = y, box``, or None if no thrusts in the box give ``y``.

        ``f = B_F^+ y + N z`` (``B_F^+ y`` is orthogonal to the null space ``N``), so the least
        thrust is the least ``||z||`` with ``f_min <= B_F^+ y + N z <= f_max``: a box test (no null
        space), an interval of the line (one dimension: in plain Python floats, the common case,
        where numpy's per-call overhead would cost more than the arithmetic), or :func:`ldp`.
        """
        k = self.null.shape[1]
        if self.rank < 5 or k > 1:
            return self._least_thrust_general(y)
        ys = y.tolist()
        fp = [sum(p * v for p, v in zip(row, ys, strict=True)) for row in self.pinv_rows]
        eps = 1e-12 * (1.0 + max(abs(v) for v in fp))
        if k == 0:
            for v, lo, hi in zip(fp, self.lo_list, self.hi_list, strict=True):
                if v < lo - eps or v > hi + eps:
                    return None
            return np.array(fp)
        zlo, zhi = -np.inf, np.inf
        for v, c, lo, hi in zip(fp, self.null_list, self.lo_list, self.hi_list, strict=True):
            if abs(c) < 1e-14:
                if v < lo - eps or v > hi + eps:
                    return None
            elif c > 0.0:
                zlo, zhi = max(zlo, (lo - v) / c), min(zhi, (hi - v) / c)
            else:
                zlo, zhi = max(zlo, (hi - v) / c), min(zhi, (lo - v) / c)
        if zlo > zhi + eps:
            return None
        z = min(max(0.0, zlo), zhi)
        return np.array([min(max(v + c * z, lo), hi)
                         for v, c, lo, hi in zip(fp, self.null_list, self.lo_list, self.hi_list,
                                                 strict=True)])  # fmt: skip

    def _least_thrust_general(self, y: np.ndarray) -> np.ndarray | None:
        fp = self.pinv @ y
        if self.rank < 5 and np.abs(self.bf @ fp - y).max() > 1e-9 * (1.0 + np.abs(y).max()):
            return None
        lo, hi = self.lo - fp, self.hi - fp  # box on N z
        nz = self.null
        if nz.shape[1] == 0:
            eps = 1e-12 * (1.0 + float(np.abs(fp).max()))
            return fp if np.all(lo <= eps) and np.all(hi >= -eps) else None
        z = ldp(np.vstack([nz, -nz]), np.concatenate([lo, -hi]))
        return None if z is None else np.clip(fp + nz @ z, self.lo, self.hi)

    def attainable(self, tau: Sequence[float]) -> bool:
        """Whether the remaining thrusters can produce ``tau`` exactly."""
        y = np.asarray(tau, dtype=float) - self.offset
        return self.free.size > 0 and self.least_thrust(y) is not None


def axis_capacity(layout: ThrusterLayout, failures: Sequence[Failure] = (), rel: float = 1e-6) -> np.ndarray:
    """Per wrench component i, the largest ``c >= 0`` with both ``+c e_i`` and ``-c e_i`` producible
    by the thrusters that have not failed (the attainable envelope along each axis; bisection on
    :meth:`Allocator.attainable`). 0 where the remaining thrusters cannot produce that axis at all."""
    alloc = Allocator(layout)
    alloc.plan({fl.index: fl.value for fl in failures})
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
