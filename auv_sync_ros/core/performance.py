"""Prescribed-performance bound and mapping of the sliding surface (paper Eqs. (18)-(20), note §4).

``rho(t) = (rho0 - rho_inf) exp(-mu t) + rho_inf`` and ``S = artanh(s / rho)``. The mapping is only
defined for ``|s| < rho``; :func:`map_surface` clamps ``z = s / rho`` to ``±Z_MAX`` instead and says so,
so a state outside the envelope yields a large but finite, bounded command, never NaN (note §6).
"""

from __future__ import annotations

import math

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
