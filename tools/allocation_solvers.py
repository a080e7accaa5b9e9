"""Solver comparison for the thrust allocation of docs/thrusters.md ("Choosing the solver").

Times one allocation of the paper_six layout (5 x 6, box limits) by each candidate on the same
random demands, side by side in one run, and its accuracy against scipy's bounded least squares.
Needs the optional qpsolvers backends (not project dependencies):

    .venv/bin/pip install qpsolvers==4.13.0 daqp==0.11.0 quadprog==0.1.14 osqp==1.1.3
    nice -n 5 .venv/bin/python tools/allocation_solvers.py [N]
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np
from scipy.optimize import lsq_linear

from auv_sync_ros.config import load_layout
from auv_sync_ros.core.actuation.allocation import Allocator

_MAX_ITER = 100


class AllocationError(ArithmeticError):
    pass


# The hand-written candidate: a bounded least squares (Stark & Parker-style primal active set) with
# the free sets' pseudo-inverses cached, as first written for stage 1 (then replaced by DAQP).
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


def main(n: int) -> None:
    lay = load_layout("paper_six")
    b, lo, hi = lay.B, lay.f_min, lay.f_max
    w = np.array([1.0, 1.0, 1.0, 10.0, 10.0])
    a = w[:, None] * b
    rng = np.random.default_rng(7)
    scale = np.array([60.0, 60.0, 60.0, 30.0, 40.0])
    taus = [rng.normal(size=5) * scale * rng.uniform(0.05, 2.0) for _ in range(n)]
    ref = [
        lsq_linear(a, w * t, bounds=(lo, hi), method="bvls", tol=1e-13, lsq_solver="exact").x for t in taus
    ]
    obj_ref = np.array([np.sum((a @ x - w * t) ** 2) for x, t in zip(ref, taus, strict=True)])
    attainable = obj_ref < 1e-14
    alloc = Allocator(lay, "constrained", w)
    eps = 1e-6  # the one-QP form's least-thrust weight (quadprog needs P > 0)
    p_mat = a.T @ a + eps * np.eye(lay.n)

    def qp(solver: str):  # type: ignore[no-untyped-def]
        import qpsolvers

        return lambda t: qpsolvers.solve_qp(p_mat, -a.T @ (w * t), lb=lo, ub=hi, solver=solver)

    def daqp_direct(t: np.ndarray) -> np.ndarray:
        import daqp

        x, _, _flag, _ = daqp.solve(
            p_mat, -a.T @ (w * t), np.zeros((0, lay.n)), hi, lo, np.zeros(lay.n, dtype=np.int32)
        )
        return np.asarray(x)

    cache: dict[bytes, np.ndarray] = {}
    pinv = np.linalg.pinv(b)

    cands = {
        "allocator: two-stage DAQP (shipped)": alloc.allocate,
        "hand-written BVLS (stage 1 only)": lambda t: bvls(a, w * t, lo, hi, pinv @ t, cache),
        "scipy lsq_linear bvls (stage 1 only)": lambda t: (
            lsq_linear(a, w * t, bounds=(lo, hi), method="bvls").x
        ),
        "scipy lsq_linear trf (stage 1 only)": lambda t: lsq_linear(a, w * t, bounds=(lo, hi)).x,
        "qpsolvers daqp (one QP, eps 1e-6)": qp("daqp"),
        "daqp.solve direct (one QP, eps 1e-6)": daqp_direct,
        "qpsolvers quadprog (one QP, eps 1e-6)": qp("quadprog"),
        "qpsolvers osqp (one QP, eps 1e-6)": qp("osqp"),
    }
    print(f"{n} demands, {int(attainable.sum())} attainable; us per allocation (this run, side by side)")
    print(
        f"{'solver':40s} {'p50':>8s} {'p99':>8s} {'max |Bf-tau| attainable':>24s} "
        f"{'max rel. obj gap':>17s} {'failed':>6s}"
    )
    for name, fn in cands.items():
        times, errs, gaps, failed = [], [], [], 0
        for t, oref, att in zip(taus, obj_ref, attainable, strict=True):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                x = fn(t)
                times.append(time.perf_counter() - t0)
            if x is None or not np.all(np.isfinite(x)):
                failed += 1
                continue
            o = float(np.sum((a @ x - w * t) ** 2))
            if att:
                errs.append(float(np.abs(b @ x - t).max()))
            else:
                gaps.append(abs(o - oref) / max(1.0, oref))
        us = np.array(times) * 1e6
        print(f"{name:40s} {np.percentile(us, 50):8.1f} {np.percentile(us, 99):8.1f} "
              f"{max(errs, default=0.0):24.2e} {max(gaps, default=0.0):17.2e} {failed:6d}")  # fmt: skip


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
