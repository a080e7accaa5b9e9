"""Prescribed-performance bound and mapping of the sliding surface (paper Eqs. (18)-(20), note §4).

``rho(t) = (rho0 - rho_inf) exp(-mu t) + rho_inf`` and ``S = artanh(s / rho)``. The mapping is only
defined for ``|s| < rho``; :func:`map_surface` clamps ``z = s / rho`` to ``±Z_MAX`` instead and says so,
so a state outside the envelope yields a large but finite, bounded command, never NaN (note §6).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

Z_MAX = 0.999
"""Largest |s/rho| the mapping uses; beyond it the envelope guard clamps (artanh(0.999) = 3.8)."""


def rho(t: float, rho0: float, rho_inf: float, mu: float) -> float:
    """Performance bound rho(t), Eq. (18) (same units as s, m/s or rad/s)."""
    return (rho0 - rho_inf) * math.exp(-mu * t) + rho_inf


def rho_dot(t: float, rho0: float, rho_inf: float, mu: float) -> float:
    """Time derivative of :func:`rho` (units of s per second)."""
    return -mu * (rho0 - rho_inf) * math.exp(-mu * t)


def map_surface(s: float, r: float) -> tuple[float, float, bool]:
    """Map one sliding-surface component into the unconstrained space, Eqs. (19)-(20).

    Parameters
    ----------
    s : float
        Sliding surface component s_i.
    r : float
        Bound rho_i(t) > 0.

    Returns
    -------
    S : float
        ``artanh(z)`` with ``z = s / r`` clamped to ``±Z_MAX``.
    m : float
        ``dS/ds = 1 / (r (1 - z^2))`` at the (clamped) z.
    clamped : bool
        True if ``|s| >= Z_MAX r`` and the guard clamped z.
    """
    z = s / r
    clamped = False
    if z >= Z_MAX:
        z, clamped = Z_MAX, True
    elif z <= -Z_MAX:
        z, clamped = -Z_MAX, True
    return math.atanh(z), 1.0 / (r * (1.0 - z * z)), clamped


def log_sech2(x: float) -> float:
    """``ln(sech^2 x)`` without underflow: ``-2 (|x| + log1p(exp(-2|x|)) - ln 2)`` (note §6)."""
    ax = abs(x)
    return -2.0 * (ax + math.log1p(math.exp(-2.0 * ax)) - math.log(2.0))


CONVERGED = 0.05
"""rho(t) counts as converged once within this share of rho_inf (on every DOF): :class:`EnvelopeCheck`."""


class EnvelopeCheck:
    """The rule by which an envelope is declared infeasible rather than violated (docs/robust-at-sea.md).

    Violations of ``|s_i| < rho_i`` while ``rho`` still shrinks say the transient is too fast; once
    it has converged (``rho_i <= (1 + CONVERGED) rho_inf_i`` on every DOF, from
    ``t_c = max_i ln((rho0_i - rho_inf_i) / (CONVERGED rho_inf_i)) / mu_i``, 11.3 s for the paper's
    gains) a bound that is violated in more than ``share`` of the samples of every ``window`` s is one
    the sea and the sensors do not allow: counting its violations says nothing more. The verdict
    names the share and the smallest multiple of the bound that the last window kept for 99 % of
    its samples (the 99th percentile of max_i |s_i| / rho_i), i.e. the bound that would be feasible.

    Parameters
    ----------
    rho0, rho_inf, mu : 5 floats
        The bound's gains (Eq. (18)).
    window : float
        Length of the sliding window (s).
    share : float
        Share of the window's samples with some ``|s_i| >= rho_i`` beyond which it is infeasible.
    """

    def __init__(self, rho0: Sequence[float], rho_inf: Sequence[float], mu: Sequence[float],
                 window: float = 10.0, share: float = 0.1) -> None:  # fmt: skip
        self.t_converged = max(
            math.log(max((r0 - ri) / (CONVERGED * ri), 1.0)) / m
            for r0, ri, m in zip(rho0, rho_inf, mu, strict=True)
        )
        self.window = window
        self.share = share
        self._samples: deque[tuple[float, float]] = deque()
        self._over = 0

    def add(self, t: float, ratio: float) -> None:
        """One sample: mission time ``t`` (s, increasing) and its ``max_i |s_i| / rho_i``."""
        if t < self.t_converged:
            return
        self._samples.append((t, ratio))
        self._over += ratio >= 1.0
        while self._samples and self._samples[0][0] <= t - self.window:
            _, r = self._samples.popleft()
            self._over -= r >= 1.0

    def verdict(self) -> str | None:
        """None while the rule does not apply (or the bound holds); else the one-line diagnosis."""
        n = len(self._samples)
        if n == 0 or self._samples[-1][0] - self._samples[0][0] < self.window * 0.99:
            return None  # not a full window since rho converged
        frac = self._over / n
        if frac <= self.share:
            return None
        q99 = sorted(r for _, r in self._samples)[min(n - 1, int(0.99 * n))]
        return (f"envelope infeasible: |s|/rho >= 1 in {100.0 * frac:.0f} % of the last {self.window:g} s "
                f"after rho converged (rule: > {100.0 * self.share:g} %); the bound held 99 % of the "
                f"window at {q99:.2f} x rho")  # fmt: skip

    @property
    def violation_share(self) -> float:
        """Share of the window's samples with some ``|s_i| >= rho_i`` (0 before rho converged)."""
        return self._over / len(self._samples) if self._samples else 0.0
