"""A desired relative pose (standoff) of AUV-S behind AUV-M, its shaping, and the docking criterion.

AUV-S tracks ``eta_d = eta_M + P(psi_M) o`` instead of ``eta_M``, with the offset
``o = (o_x, o_y, o_z, o_psi)`` given in AUV-M's heading frame (x ahead, y starboard, z down, rotated
by AUV-M's yaw only) plus a relative heading; theta has no offset. With
``P(psi) o = (c o_x - s o_y, s o_x + c o_y, o_z, 0, o_psi)`` the error model becomes
(derivation: ``docs/operations.md``)::

    E1 = eta_S - eta_M - P o
    E2 = eta_dot_S - eta_dot_M - (P' o r + P o_dot)                     r = psi_dot_M
    eta_dd_d = eta_dd_M + P o_dd + 2 r P' o_dot + r_dot P' o - r^2 P o    (feed-forward ff)

and the body command feeds ``ff`` forward next to the master's input term, so that
``E2_dot = tau + a_S - a_M`` holds unchanged: every control law is untouched, and an offset of
zero is the paper's mission to the bit (the standoff is then off: :attr:`Standoff.engaged`).

The offset the controller uses is *shaped* (:class:`Standoff`): a critically damped second-order
filter of bandwidth ``standoff.bandwidth`` with its rate and acceleration limited, giving a
reference with a continuous position and rate and a bounded, piecewise-constant acceleration
(held over the sample, like the command). A goal change therefore moves neither E1 nor E2: the
prescribed-performance bound rho(t) is kept (no restart), and the shaped reference moves inside
it. An engaged standoff starts from AUV-S's own relative pose and rate, so E1(0) = E2(0) = 0 in
x, y, z, psi however far away AUV-S starts: the approach is the shaped reference's, at its limits.

Kernels (:func:`standoff_errors`, :func:`master_yaw_accel`) are compiled by ``core/fast.py``;
the filter (:meth:`Standoff.reference`) runs in Python everywhere, like the acoustic link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.vehicle import Vec5, VehicleParams, body_to_earth, earth_terms, input_gain
from auv_sync_ros.errors import ConfigError

Vec4 = tuple[float, float, float, float]
Ref = tuple[float, ...]
"""A shaped reference at one sample: ``(o, o_dot, o_dd)``, 4 floats each (x, y, z, psi)."""

ZERO4: Vec4 = (0.0, 0.0, 0.0, 0.0)
_OFF_UNIT = "m, m, m, rad"


def offset_problem(o: Sequence[float], min_distance: float) -> str | None:
    """Why the offset ``o`` (4 floats) is refused, or None. Zero is the paper's synchronization
    (co-located poses, no hull model); any other offset must keep AUV-S ``min_distance`` from
    AUV-M's origin, and every element must be finite."""
    if len(o) != 4:
        return f"must have 4 elements (x, y, z, psi), got {len(o)}"
    if not all(math.isfinite(float(v)) for v in o):
        return f"must be finite, got {list(o)}"
    d = math.sqrt(float(o[0]) ** 2 + float(o[1]) ** 2 + float(o[2]) ** 2)
    if any(float(v) != 0.0 for v in o) and d < min_distance:
        return f"{d:.3g} m from AUV-M is inside its hull (standoff.min_distance = {min_distance:g} m)"
    if abs(float(o[3])) > math.pi:
        return f"relative heading must be in [-pi, pi], got {float(o[3]):g}"
    return None


@dataclass(frozen=True)
class StandoffParams:
    """The mission's offset schedule and its shaping (scenario keys ``standoff.*``).

    The target is ``offset`` (the controller's key) from t = 0, then ``dock_offset`` from
    ``dock_time`` on (0: never), approached at ``dock_max_rate``.
    """

    dock_offset: Vec4 = param(ZERO4, "docking pose relative to AUV-M (as offset), the target from "
                              "dock_time on", unit=_OFF_UNIT, lo=-1e3, hi=1e3)  # fmt: skip
    dock_time: float = param(0.0, "time the target switches from offset to dock_offset (0: never)",
                             unit="s", lo=0.0, hi=1e7)  # fmt: skip
    bandwidth: float = param(0.2, "natural frequency of the critically damped offset filter", unit="rad/s",
                             lo=0.0, lo_open=True, hi=10.0)  # fmt: skip
    max_rate: Vec4 = param((0.5, 0.5, 0.5, 0.1), "limit of the shaped offset's rate",
                           unit="m/s, m/s, m/s, rad/s", lo=0.0, lo_open=True, hi=100.0)  # fmt: skip
    dock_max_rate: Vec4 = param((0.1, 0.1, 0.1, 0.05), "limit of the shaped offset's rate after dock_time",
                                unit="m/s, m/s, m/s, rad/s", lo=0.0, lo_open=True, hi=100.0)  # fmt: skip
    max_accel: Vec4 = param((0.1, 0.1, 0.1, 0.02), "limit of the shaped offset's acceleration",
                            unit="m/s^2, m/s^2, m/s^2, rad/s^2", lo=0.0, lo_open=True, hi=100.0)  # fmt: skip
    min_distance: float = param(1.5, "a nonzero offset closer than this to AUV-M is refused (its hull)",
                                unit="m", lo=0.0, hi=100.0)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "standoff.")
        problem = offset_problem(self.dock_offset, self.min_distance)
        if problem:
            raise ConfigError("standoff.dock_offset", problem)


@dataclass(frozen=True)
class DockingParams:
    """The success criterion of a docking mission (scenario keys ``docking.*``): AUV-S within the
    tolerances of the docking pose (``standoff.dock_offset``) for ``dwell`` seconds."""

    position_tolerance: float = param(0.1, "docked: distance to the docking pose below this", unit="m",
                                      lo=0.0, lo_open=True, hi=100.0)  # fmt: skip
    heading_tolerance: float = param(0.05, "docked: |heading error to the docking pose| below this",
                                     unit="rad", lo=0.0, lo_open=True, hi=math.pi)  # fmt: skip
    dwell: float = param(5.0, "docked once both tolerances held this long", unit="s", lo=0.0, hi=1e5)

    def __post_init__(self) -> None:
        validate(self, "docking.")


# --- kernels (compiled by core/fast.py) ------------------------------------------------------


def master_yaw_accel(x_m: Sequence[float], pm: VehicleParams, u_m: Sequence[float]) -> float:
    """AUV-M's earth yaw acceleration ``psi_dd_M`` from its model and input (the paper's knowledge)."""
    _, am = earth_terms(x_m, pm)
    return input_gain(x_m, pm, u_m)[4] + am[4]


def standoff_errors(
    errs: tuple[Vec5, Vec5, Vec5, Vec5], x_m: Sequence[float], psi_dd: float, ref: Sequence[float]
) -> tuple[Vec5, Vec5, Vec5, Vec5]:
    """``(E1, E2, a_S - a_M, f_m)`` of :func:`~auv_sync_ros.core.controllers._errors` moved to the
    standoff ``ref`` (:data:`Ref`): E1 and E2 relative to ``eta_M + P o``, the feed-forward ``ff``
    added to the master's input term ``f_m``; ``a_S - a_M`` unchanged (module docstring)."""
    e1, e2, da, fm = errs
    ox, oy, oz, op = ref[0], ref[1], ref[2], ref[3]
    vx, vy, vz, vp = ref[4], ref[5], ref[6], ref[7]
    ax, ay, az, ap = ref[8], ref[9], ref[10], ref[11]
    c, s = math.cos(x_m[4]), math.sin(x_m[4])
    r = x_m[9] / math.cos(x_m[3])  # psi_dot_M = r / cos(theta), the kinematics of R
    px, py = c * ox - s * oy, s * ox + c * oy  # P o
    qx, qy = c * vx - s * vy, s * vx + c * vy  # P o_dot
    d1x, d1y = px, py
    d2x, d2y = -py * r + qx, px * r + qy  # P' o r + P o_dot, with P' o = (-py, px)
    r2 = r * r
    ffx = c * ax - s * ay - 2.0 * r * qy - psi_dd * py - r2 * px
    ffy = s * ax + c * ay + 2.0 * r * qx + psi_dd * px - r2 * py
    return (
        (e1[0] - d1x, e1[1] - d1y, e1[2] - oz, e1[3], e1[4] - op),
        (e2[0] - d2x, e2[1] - d2y, e2[2] - vz, e2[3], e2[4] - vp),
        da,
        (fm[0] + ffx, fm[1] + ffy, fm[2] + az, fm[3], fm[4] + ap),
    )


def relative_pose(x_m: Sequence[float], x_s: Sequence[float]) -> tuple[Vec4, Vec4]:
    """AUV-S's pose and rate relative to AUV-M in AUV-M's heading frame: the offset ``o`` and
    ``o_dot`` for which E1 = E2 = 0 in x, y, z, psi (inverts :func:`standoff_errors`' shift)."""
    em, es = body_to_earth(x_m), body_to_earth(x_s)
    c, s = math.cos(em[4]), math.sin(em[4])
    r = em[9]
    dx, dy = es[0] - em[0], es[1] - em[1]
    ox, oy = c * dx + s * dy, -s * dx + c * dy
    # eta_dot_S - eta_dot_M = P' o r + P o_dot  ->  P o_dot = d - r (-py, px), with P o = (dx, dy)
    qx, qy = es[5] - em[5] + r * dy, es[6] - em[6] - r * dx
    return (
        (ox, oy, es[2] - em[2], es[4] - em[4]),
        (c * qx + s * qy, -s * qx + c * qy, es[7] - em[7], es[9] - em[9]),
    )


def dock_error(x_m: Sequence[float], x_s: Sequence[float], dock: Sequence[float]) -> tuple[float, float]:
    """Distance (m) and |heading error| (rad) of AUV-S from the docking pose ``eta_M + P dock``."""
    c, s = math.cos(x_m[4]), math.sin(x_m[4])
    ex = x_s[0] - x_m[0] - (c * dock[0] - s * dock[1])
    ey = x_s[1] - x_m[1] - (s * dock[0] + c * dock[1])
    ez = x_s[2] - x_m[2] - dock[2]
    return math.sqrt(ex * ex + ey * ey + ez * ez), abs(x_s[4] - x_m[4] - dock[3])


# --- the shaped reference ----------------------------------------------------------------------


class Standoff:
    """The shaped offset of one controller (one per mission, stepped once per sample).

    ``target`` is the offset given (scenario ``offset``, a runtime parameter, the
    ``auv_s/sync/offset`` topic); :meth:`reference` returns the shaped ``(o, o_dot, o_dd)`` at
    sample k and advances the filter by dt (``o_dd`` is held over the sample)::

        a = clip(w^2 (target - o) - 2 w o_dot, +-max_accel)
        o_dot+ = o_dot + dt a, kept within +-max(max_rate, |o_dot|)  (a recomputed from it)
        o+ = o + dt (o_dot + o_dot+) / 2                              (exact for constant a)

    Off (:attr:`engaged` False) while every target so far was zero: the paper's mission.
    """

    def __init__(self, offset: Sequence[float], params: StandoffParams, dt: float) -> None:
        self.params = params
        self.dt = dt
        self.offset: Vec4 = tuple(float(v) for v in offset)  # type: ignore[assignment]
        self.override: Vec4 | None = None
        self.override_t = 0.0
        self.o: list[float] = [0.0] * 4
        self.v: list[float] = [0.0] * 4
        self.started = False
        self.reseed = self.scheduled()  # the first reference starts from AUV-S's relative pose
        self.engaged = self.scheduled()
        self.goals: list[tuple[int, Vec4]] = []

    def scheduled(self) -> bool:
        """Whether the schedule ever asks for a nonzero offset."""
        p = self.params
        return any(self.offset) or (p.dock_time > 0.0 and any(p.dock_offset))

    def set_target(self, offset: Sequence[float], t: float) -> None:
        """A runtime goal given at time ``t`` (checked by the caller with :func:`offset_problem`):
        it replaces the schedule's target until the schedule's next switch (``dock_time``)."""
        goal: Vec4 = tuple(float(v) for v in offset)  # type: ignore[assignment]
        self.override, self.override_t = goal, t
        if any(goal):
            self.engaged = True
        if not self.started:
            self.reseed = False  # a goal before the first sample: from the paper's pose, shaped

    def add_goal(self, offset: Sequence[float], at_ns: int) -> None:
        """A runtime goal to apply at the first sample stamped ``at_ns`` or later (a node's
        stamps, ns): two nodes given the same goal apply it at the same sample."""
        goal: Vec4 = tuple(float(v) for v in offset)  # type: ignore[assignment]
        if (at_ns, goal) not in self.goals:
            self.goals.append((at_ns, goal))
            self.goals.sort(key=lambda g: g[0])

    def apply_due(self, ns: int, t: float) -> None:
        """Apply the goals due at the sample stamped ``ns`` (mission time ``t``)."""
        while self.goals and self.goals[0][0] <= ns:
            self.set_target(self.goals.pop(0)[1], t)

    def reset(self) -> None:
        """Back to the schedule, as built (runtime goals dropped)."""
        self.o, self.v, self.started, self.override = [0.0] * 4, [0.0] * 4, False, None
        self.engaged = self.reseed = self.scheduled()
        self.goals = []

    def restart(self) -> None:
        """Keep the goals; the next :meth:`reference` starts from AUV-S's relative pose then (a
        controller resuming after it commanded nothing for a while)."""
        self.started = False
        self.reseed = self.engaged

    def target(self, t: float) -> tuple[Vec4, Vec4]:
        """The goal at time t and its rate limit."""
        p = self.params
        docking = p.dock_time > 0.0 and t >= p.dock_time - 1e-9
        if docking and self.override is not None and self.override_t < p.dock_time - 1e-9:
            self.override = None  # the schedule's switch replaces a goal given before it
        goal = self.override if self.override is not None else (p.dock_offset if docking else self.offset)
        return goal, (p.dock_max_rate if docking else p.max_rate)

    def reference(self, t: float, x_m: Sequence[float], x_s: Sequence[float]) -> Ref | None:
        """The shaped offset at time ``t`` (None while not engaged), then one filter step."""
        if not self.engaged:
            return None
        if not self.started:
            self.started = True
            if self.reseed:
                o0, v0 = relative_pose(x_m, x_s)
                self.o, self.v = list(o0), list(v0)
        goal, vmax = self.target(t)
        p, dt = self.params, self.dt
        w = p.bandwidth
        acc = [0.0] * 4
        o, v = self.o, self.v
        ref = (*o, *v)
        for i in range(4):
            a = w * w * (goal[i] - o[i]) - 2.0 * w * v[i]
            am = p.max_accel[i]
            a = am if a > am else (-am if a < -am else a)
            vn = v[i] + dt * a
            cap = vmax[i]
            if vn > cap:
                vn = max(min(vn, v[i]), cap)
            elif vn < -cap:
                vn = min(max(vn, v[i]), -cap)
            acc[i] = (vn - v[i]) / dt
            o[i] += dt * 0.5 * (v[i] + vn)
            v[i] = vn
        return (*ref, *acc)


def shift_table(xm: NDArray[np.float64], ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Rows of :func:`standoff_errors`' shifts of E1 and E2 for AUV-M's states ``xm`` (N, 10) and the
    references ``ref`` (N, 12): what a Trajectory's true E1, E2 subtract."""
    c, s = np.cos(xm[:, 4]), np.sin(xm[:, 4])
    r = xm[:, 9] / np.cos(xm[:, 3])
    ox, oy, oz, op, vx, vy, vz, vp = (ref[:, i] for i in range(8))
    px, py = c * ox - s * oy, s * ox + c * oy
    qx, qy = c * vx - s * vy, s * vx + c * vy
    zero = np.zeros_like(ox)
    return (np.column_stack([px, py, oz, zero, op]),
            np.column_stack([-py * r + qx, px * r + qy, vz, zero, vp]))  # fmt: skip


class DockingCheck:
    """The docking criterion over a mission, sample by sample (the monitor live, the metrics after).

    AUV-S is *docked* once its distance to the docking pose stayed below
    ``docking.position_tolerance`` and its heading error below ``docking.heading_tolerance`` for
    ``docking.dwell`` seconds; ``docking_time`` is the time that happened (the end of the dwell).
    """

    def __init__(self, dock: Sequence[float], params: DockingParams) -> None:
        self.dock = tuple(float(v) for v in dock)
        self.params = params
        self.since: float | None = None
        self.docking_time: float | None = None
        self.distance = math.nan
        self.heading = math.nan

    @property
    def docked(self) -> bool:
        return self.docking_time is not None

    def step(self, t: float, x_m: Sequence[float], x_s: Sequence[float]) -> bool:
        """Take the states at time t; True at the sample AUV-S becomes docked."""
        self.distance, self.heading = dock_error(x_m, x_s, self.dock)
        p = self.params
        if self.distance < p.position_tolerance and self.heading < p.heading_tolerance:
            if self.since is None:
                self.since = t
            if self.docking_time is None and t - self.since >= p.dwell - 1e-9:
                self.docking_time = t
                return True
        else:
            self.since = None
        return False
