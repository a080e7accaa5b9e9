"""The navigation filter of one vehicle: a multi-rate EKF with delayed-fix re-fusion and gating.

State (14): ``s = (x, y, z, theta, psi, u, v, w, q, r, b_q, b_r, e_theta, e_psi)``: the vehicle's
10-state (NED pose, FRD body velocity; psi unwrapped, as the controller wants it), the gyro biases
of q, r and the AHRS's slowly varying pitch and yaw errors (the AHRS reads ``theta + e_theta``).
Derivation, and why an EKF rather than a UKF: ``docs/navigation.md``.

* **Prediction** over ``[t_k-1, t_k)`` (:func:`ekf_predict`): model-aided, one RK4 step of the
  vehicle's own model, Eq. (1) (:func:`~auv_sync_ros.core.vehicle.body_rhs`), under the body
  wrench the vehicle commanded over the sample (AUV-S: its controller's command; AUV-M: its fixed
  input); or kinematic, ``eta_dot = R(eta) nu``, ``nu_dot = 0``. Biases and the AHRS's errors are
  random walks (for a Gauss-Markov error of std sigma and correlation time T_c, ``Q = 2 sigma^2 / T_c``
  matches its increments over times short against T_c).
  Covariance ``P <- F P F^T + Q dt``, ``F = I + A dt``, ``A = df/ds`` (:func:`process_jacobian`).
* **Measurements** are linear in the state (AHRS ``theta + e_theta``, ``psi + e_psi``, gyro
  ``q + b_q``, ``r + b_r``, DVL ``u v w``, depth ``z``, USBL ``x y z``): ``z = H s + v``; yaw
  innovations are wrapped to (-pi, pi]. Each sensor's rows are fused jointly (:func:`ekf_update`,
  row by row), gated by its squared Mahalanobis distance ``y^T S^-1 y >= threshold^2``
  (robot_localization's rule).
* **Delayed fixes** (USBL and relative, stamped ``t_j``, arriving at ``t_k``): the filter keeps its
  history (posterior, input and readings of each sample, ``history_length`` seconds), goes back to
  the posterior at ``t_j``, fuses the fix there and re-runs ``j+1 .. k`` (robot_localization's
  ``smooth_lagged_data``). The result is exactly the filter that had the fix at ``t_j``.
* **Relative fixes** (AUV-S, ``pose2``): AUV-S's position relative to AUV-M at ``t_j`` plus AUV-M's
  estimate of ``t_j`` (:meth:`Estimator.reference`) is a fix of AUV-S in AUV-M's navigation frame,
  fused with the relative fix's own variance: AUV-S navigates relative to AUV-M, so the error of
  the difference the controller regulates is the relative fix's, not the sum of two absolute
  errors. AUV-S's position is kept in that frame (shifted with AUV-M's corrections), the first fix
  enters it (AUV-M's covariance added before it is fused), and the covariance it outputs adds
  AUV-M's position covariance of the sample on the axes the fix is fused on (``pose2_config``),
  the uncertainty of that frame, so it stays a covariance of the error against the truth.
* **Output**: each correction (the step a sample's fusion makes, ``s_k - s_k^-``) reaches the
  published odometry through a first-order lag of ``output_time_constant`` (PX4 EKF2's output
  filter); the published covariance adds that of the part held back (:meth:`Estimator._output`).
  The filter's own state is unchanged by it. 0 publishes the filter's state, as robot_localization does.
* **Bad readings**: NaN/Inf, a negative variance or an absurd value (:data:`MAX_SPEED` and its
  neighbours) is refused
  and counted, never fused.

The numerical steps are module-level kernels on ndarrays/tuples of floats (the style of
:mod:`auv_sync_ros.core.vehicle`'s): :func:`predict_kernel` (RK4 of Eq. (1), :func:`process_jacobian`,
``F P F^T + Q dt``) and :func:`update_kernel` (the gated row-by-row update). :class:`Estimator`
holds the state and history and calls them compiled by numba (:func:`kernels`: the same code
objects, cached on disk, compiled once per source version under a lock); :func:`ekf_predict` and
:func:`ekf_update` are their plain-argument front ends.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auv_sync_ros.core.navigation.sensors import (
    Readings,
    RelativeReading,
    UsblReading,
    VehicleSensors,
    wrap,
)
from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.vehicle import THETA_LIMIT, VehicleParams, body_rhs, rk4_step
from auv_sync_ros.errors import ConfigError, ModelError

Array = NDArray[np.float64]
Spec = NDArray[np.int64]
N = 14
"""State dimension."""

SENSORS = ("imu0", "twist0", "pose0", "pose1", "pose2")
"""robot_localization names of the inputs: AHRS/IMU, DVL (twist), depth (pose z), USBL (pose x y z),
relative fix in AUV-M's frame (pose x y z; AUV-S)."""

RL_LAYOUT = (
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "vx",
    "vy",
    "vz",
    "vroll",
    "vpitch",
    "vyaw",
    "ax",
    "ay",
    "az",
)
"""robot_localization's 15-element ``*_config`` layout."""

_SUPPORTED = {
    "imu0": ("pitch", "yaw", "vpitch", "vyaw"),
    "twist0": ("vx", "vy", "vz"),
    "pose0": ("z",),
    "pose1": ("x", "y", "z"),
    "pose2": ("x", "y", "z"),
}
"""What each input can fuse in this 5-DOF model (no roll, no accelerations)."""

_STATE_OF = {"x": 0, "y": 1, "z": 2, "pitch": 3, "yaw": 4, "vx": 5, "vy": 6, "vz": 7, "vpitch": 8, "vyaw": 9}

MAX_ANGLE, MAX_RATE, MAX_SPEED, MAX_POSITION, DEPTH_RANGE = 10.0, 10.0, 20.0, 1e6, (-1e3, 1.2e4)
"""Readings beyond these are absurd and refused: |pitch| < THETA_LIMIT and |yaw| <= 10 rad, |q|, |r|
<= 10 rad/s, |u|, |v|, |w| <= 20 m/s, |x|, |y|, |z| <= 1e6 m, depth in [-1e3, 1.2e4] m."""

_VAR_FLOOR = 1e-12


def _mask(*names: str) -> tuple[float, ...]:
    return tuple(1.0 if n in names else 0.0 for n in RL_LAYOUT)


@dataclass(frozen=True)
class EstimatorParams:
    """The navigation filter of one vehicle (``navigation.<vehicle>.*``; robot_localization names)."""

    name: str = field(default="", compare=False)
    frequency: float = param(100.0, "output rate of the odometry; must be the controller rate 1/dt",
                             unit="Hz", lo=0.0, lo_open=True, hi=1000.0, read_only=True)  # fmt: skip
    sensor_timeout: float = param(
        2.0, "an input silent longer than this is reported (WARN; every input silent: ERROR)", unit="s",
        lo=0.0, lo_open=True, hi=3600.0, read_only=True,
    )  # fmt: skip
    history_length: float = param(
        2.0, "how far back a delayed measurement is re-fused (older ones are refused)", unit="s", lo=0.0,
        hi=60.0, read_only=True,
    )  # fmt: skip
    output_time_constant: float = param(
        0.25, "time constant of the first-order lag through which each correction of the filter's state "
        "reaches the published odometry (PX4 EKF2's output filter, EKF2_TAU_POS/VEL); 0: the filter's "
        "state itself, as robot_localization publishes it (for a kinematic filter, whose corrections carry "
        "the vehicle's accelerations)", unit="s", lo=0.0, hi=60.0, read_only=True,
    )  # fmt: skip
    model_aided: bool = param(True, "predict with the vehicle's model under its own command (else "
                              "kinematic: constant body velocity)", read_only=True)  # fmt: skip
    process_noise_covariance: tuple[float, ...] = param(
        (1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 4e-10, 4e-10, 2.45e-6, 6.125e-5),
        "diagonal of the process noise spectral density Q of x y z theta psi u v w q r b_q b_r e_theta "
        "e_psi (Q dt per sample; the AHRS errors': 2 sigma^2 / T_c of sensors.*.imu's defaults)",
        unit="state unit^2/s", length=14, lo=0.0, hi=1e6, read_only=True,
    )  # fmt: skip
    initial_estimate_covariance: tuple[float, ...] = param(
        (0.01, 0.01, 0.01, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-6, 1e-6, 2.5e-7, 2.5e-7, 1.225e-5, 3.0625e-4),
        "diagonal of the initial covariance P0 of x y z theta psi u v w q r b_q b_r e_theta e_psi (the AHRS "
        "errors': sigma^2 of sensors.*.imu's defaults)", unit="state unit^2", length=14, lo=0.0,
        lo_open=True, hi=1e6, read_only=True,
    )  # fmt: skip
    imu0_config: tuple[float, ...] = param(
        _mask("pitch", "yaw", "vpitch", "vyaw"), "AHRS/IMU: which of robot_localization's 15 variables to "
        "fuse (1/0; pitch yaw vpitch vyaw supported)", unit="1", length=15, lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    twist0_config: tuple[float, ...] = param(
        _mask("vx", "vy", "vz"), "DVL: which of the 15 variables to fuse (vx vy vz supported)", unit="1",
        length=15, lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    pose0_config: tuple[float, ...] = param(
        _mask("z"), "depth: which of the 15 variables to fuse (z supported)", unit="1", length=15, lo=0.0,
        hi=1.0, read_only=True,
    )  # fmt: skip
    pose1_config: tuple[float, ...] = param(
        _mask("x", "y", "z"), "USBL: which of the 15 variables to fuse (x y z supported)", unit="1",
        length=15,
        lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    pose2_config: tuple[float, ...] = param(
        _mask("x", "y"), "relative fix to AUV-M (AUV-S): which of the 15 variables to fuse (x y z supported; "
        "z off by default: both depths are absolute and 10x as frequent)", unit="1", length=15, lo=0.0,
        hi=1.0, read_only=True,
    )  # fmt: skip
    imu0_pose_rejection_threshold: float = param(
        1e6, "Mahalanobis gate of the AHRS attitude (reject if d^2 >= threshold^2)", unit="1", lo=0.0,
        lo_open=True, read_only=True,
    )  # fmt: skip
    imu0_twist_rejection_threshold: float = param(1e6, "Mahalanobis gate of the gyro rates", unit="1", lo=0.0,
                                                  lo_open=True, read_only=True)  # fmt: skip
    twist0_rejection_threshold: float = param(1e6, "Mahalanobis gate of the DVL", unit="1", lo=0.0,
                                              lo_open=True, read_only=True)  # fmt: skip
    pose0_rejection_threshold: float = param(1e6, "Mahalanobis gate of the depth", unit="1", lo=0.0,
                                             lo_open=True, read_only=True)  # fmt: skip
    pose1_rejection_threshold: float = param(1e6, "Mahalanobis gate of the USBL fix", unit="1", lo=0.0,
                                             lo_open=True, read_only=True)  # fmt: skip
    pose2_rejection_threshold: float = param(1e6, "Mahalanobis gate of the relative fix", unit="1", lo=0.0,
                                             lo_open=True, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        p = f"{self.name}." if self.name else ""
        validate(self, p)
        for s in SENSORS:
            cfg = getattr(self, f"{s}_config")
            for i, v in enumerate(cfg):
                if v not in (0.0, 1.0):
                    raise ConfigError(f"{p}{s}_config[{i}]", f"must be 0 or 1, got {v:g}")
                if v and RL_LAYOUT[i] not in _SUPPORTED[s]:
                    raise ConfigError(f"{p}{s}_config[{i}]",
                                      f"{RL_LAYOUT[i]} cannot be fused from {s} in the "
                                      f"5-DOF model (supported: {', '.join(_SUPPORTED[s])})")  # fmt: skip

    def fused(self, sensor: str) -> tuple[str, ...]:
        """The variables of ``sensor`` this filter fuses, in robot_localization's order."""
        cfg = getattr(self, f"{sensor}_config")
        return tuple(n for n, v in zip(RL_LAYOUT, cfg, strict=True) if v)


def _estimator_params(v: str) -> EstimatorParams:
    return EstimatorParams(name=f"navigation.{v}")


MODES = ("odometry", "estimator")


@dataclass(frozen=True)
class Navigation:
    """What the controller is fed: ``odometry`` (the plants' odometry, today's behaviour) or
    ``estimator`` (each vehicle's sensors through its filter); the filters of both vehicles."""

    mode: str = param("odometry", "what the controller is fed: odometry (the plants' odometry, noisy if "
                      "noise.* says so) or estimator (sensors.* through each vehicle's EKF)", choices=MODES,
                      read_only=True)  # fmt: skip
    master: EstimatorParams = field(default_factory=lambda: _estimator_params("master"))
    slave: EstimatorParams = field(default_factory=lambda: _estimator_params("slave"))

    def __post_init__(self) -> None:
        validate(self, "navigation.")

    @property
    def on(self) -> bool:
        return self.mode == "estimator"


# -- the numerical steps ------------------------------------------------------------------------


def _kinematic_rhs(
    t: float, x: Sequence[float], u: Sequence[float], params: VehicleParams
) -> tuple[float, ...]:
    """``eta_dot = R(eta) nu``, ``nu_dot = 0`` (the constant-velocity process model)."""
    th, ps, uu, vv, ww, rr = x[3], x[4], x[5], x[6], x[7], x[9]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    return (cp * ct * uu - sp * vv + cp * st * ww, sp * ct * uu + cp * vv + sp * st * ww, -st * uu + ct * ww,
            x[8], rr / ct, 0.0, 0.0, 0.0, 0.0, 0.0)  # fmt: skip


def process_jacobian(x: Sequence[float], params: VehicleParams, aided: bool) -> Array:
    """``A = df/ds`` (14 x 14) of the process model at ``x`` (the 10-state; the biases and the AHRS's
    errors do not enter).

    Kinematics ``eta_dot = R(eta) nu`` (rows 0-4); kinetics of Eq. (1) for diagonal M and D
    (rows 5-9, ``d(n |v| v)/dv = 2 n |v|``) when ``aided``; zero rows for the biases and errors.
    """
    th, ps, uu, vv, ww, qq, rr = x[3], x[4], x[5], x[6], x[7], x[8], x[9]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    a = np.zeros((N, N))
    a[0, 3] = -cp * st * uu + cp * ct * ww
    a[0, 4] = -sp * ct * uu - cp * vv - sp * st * ww
    a[0, 5], a[0, 6], a[0, 7] = cp * ct, -sp, cp * st
    a[1, 3] = -sp * st * uu + sp * ct * ww
    a[1, 4] = cp * ct * uu - sp * vv + cp * st * ww
    a[1, 5], a[1, 6], a[1, 7] = sp * ct, cp, sp * st
    a[2, 3] = -ct * uu - st * ww
    a[2, 5], a[2, 7] = -st, ct
    a[3, 8] = 1.0
    a[4, 3] = rr * st / (ct * ct)
    a[4, 9] = 1.0 / ct
    if aided:
        m11, m22, m33, _, _ = params.inertia
        i1, i2, i3, i4, i5 = params.inv_inertia
        l1, l2, l3, l4, l5 = params.linear_damping
        n1, n2, n3, n4, n5 = params.quadratic_damping
        a[5, 5] = -(l1 + 2.0 * n1 * abs(uu)) * i1
        a[5, 6], a[5, 7], a[5, 8], a[5, 9] = m22 * rr * i1, -m33 * qq * i1, -m33 * ww * i1, m22 * vv * i1
        a[6, 5], a[6, 6], a[6, 9] = -m11 * rr * i2, -(l2 + 2.0 * n2 * abs(vv)) * i2, -m11 * uu * i2
        a[7, 5], a[7, 7], a[7, 8] = m11 * qq * i3, -(l3 + 2.0 * n3 * abs(ww)) * i3, m11 * uu * i3
        a[8, 3] = -params.bg * params.weight * ct * i4
        a[8, 5], a[8, 7], a[8, 8] = (
            -(m11 - m33) * ww * i4,
            -(m11 - m33) * uu * i4,
            -(l4 + 2.0 * n4 * abs(qq)) * i4,
        )
        a[9, 5], a[9, 6], a[9, 9] = (
            -(m22 - m11) * vv * i5,
            -(m22 - m11) * uu * i5,
            -(l5 + 2.0 * n5 * abs(rr)) * i5,
        )
    return a


def predict_kernel(
    s: Array, p: Array, u: tuple[float, ...], params: VehicleParams, dt: float, q: Array, aided: bool
) -> tuple[Array, Array, bool]:
    """The kernel of :func:`ekf_predict` (compiled, :func:`kernels`): ``(s, P, in_domain)``."""
    x10 = (s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9])
    if aided:
        xn = rk4_step(body_rhs, 0.0, x10, u, dt, params)
    else:
        xn = rk4_step(_kinematic_rhs, 0.0, x10, u, dt, params)
    total = 0.0
    for v in xn:
        total += v
    ok = abs(xn[3]) < THETA_LIMIT and math.isfinite(total)
    sn = s.copy()
    for i in range(10):
        sn[i] = xn[i]
    fm = process_jacobian(x10, params, aided)
    fm *= dt
    fm += np.eye(N)
    return sn, fm @ p @ fm.T + q * dt, ok


def output_kernel(
    held: Array, held_cov: Array, s: Array, s_pred: Array, p: Array, p_pred: Array, a: float
) -> tuple[tuple[float, ...], Array]:
    """The kernel of :meth:`Estimator._output` (compiled, :func:`kernels`): the held-back corrections
    ``h <- a (h + s - s^-)`` and their covariance ``H <- a^2 (H + P^- - P)``, updated in place; returns
    the published 10-state ``s - h`` and covariance ``P + H``."""
    a2 = a * a
    for i in range(N):
        held[i] = a * (held[i] + (s[i] - s_pred[i]))
        for j in range(N):
            held_cov[i, j] = a2 * (held_cov[i, j] + (p_pred[i, j] - p[i, j]))
    x = (s[0] - held[0], s[1] - held[1], s[2] - held[2], s[3] - held[3], s[4] - held[4],
         s[5] - held[5], s[6] - held[6], s[7] - held[7], s[8] - held[8], s[9] - held[9])  # fmt: skip
    return x, p + held_cov


def ekf_predict(
    s: Array, p: Array, u: Sequence[float], params: VehicleParams, dt: float, q: Array, aided: bool
) -> tuple[Array, Array]:
    """One prediction over ``[t, t + dt)`` under the held body wrench ``u``: ``(s, P)`` at ``t + dt``.

    Mean: one RK4 step of Eq. (1) (``aided``) or of the kinematics; covariance
    ``F P F^T + diag(q) dt`` with ``F = I + A(s) dt``.

    Raises
    ------
    ModelError
        If the predicted state is non-finite or pitched to the model's limit (the filter diverged).
    """
    k = kernels()
    sn, pn, ok = k.predict(s, p, _floats(u), k.consts(params), float(dt), q, bool(aided))
    if not ok:
        raise ModelError(f"{params.name} estimator: the predicted state left the model's domain (diverged)")
    return sn, pn


Scalar = tuple[int, int, float, float, bool]
"""One scalar measurement ``z = s[i] (+ s[j] if j >= 0) + v``, ``v ~ N(0, r)``: ``(i, j, z, r, angle)``;
an ``angle``'s innovation is wrapped to (-pi, pi]."""


def update_kernel(
    s: Array, p: Array, values: tuple[float, ...], var: tuple[float, ...], spec: Spec, gate: float
) -> tuple[Array, Array, float, bool]:
    """The kernel of :func:`ekf_update` (compiled, :func:`kernels`).

    ``spec`` (rows x 4 ints): per scalar row, the index ``f`` of its value in ``values`` / ``var``,
    the state ``i``, the second state ``j`` (-1: none) and 1 if an angle. Variances are floored at
    1e-12 (a zero covariance would make the filter certain).
    """
    s2 = s.copy()
    p2 = p.copy()
    ph = np.empty(N)
    d2 = 0.0
    for n in range(spec.shape[0]):
        f, i, j = spec[n, 0], spec[n, 1], spec[n, 2]
        r = max(var[f], _VAR_FLOOR)
        # ph = P H^T, copied: p2 is written below
        if j < 0:
            for a in range(N):
                ph[a] = p2[a, i]
            y = values[f] - s2[i]
            sv = ph[i] + r
        else:
            for a in range(N):
                ph[a] = p2[a, i] + p2[a, j]
            y = values[f] - s2[i] - s2[j]
            sv = ph[i] + ph[j] + r
        if spec[n, 3]:
            y = wrap(y)
        if not sv > 0.0:
            return s, p, math.inf, False
        d2 += y * y / sv
        for a in range(N):
            ka = ph[a] / sv
            s2[a] += ka * y
            for b in range(N):
                p2[a, b] -= ka * ph[b]
    if not d2 < gate * gate:
        return s, p, d2, False
    return s2, p2, d2, True


def ekf_update(s: Array, p: Array, rows: Sequence[Scalar], gate: float) -> tuple[Array, Array, float, bool]:
    """Fuse one reading (its scalar ``rows``, independent noises): ``(s, P, d2, accepted)``.

    The rows are processed one after the other (each innovation from the state updated by the
    previous rows), which for a diagonal R is the joint update ``K = P H^T S^-1`` exactly, at a
    fraction of its cost; and the sum of the scalar ``y_i^2 / S_i`` is the joint squared
    Mahalanobis distance ``d2 = y^T S^-1 y``, ``S = H P H^T + R`` (the chain rule of the Gaussian
    likelihood). The reading is rejected, state untouched, when ``d2 >= gate^2``
    (robot_localization's rule). Variances are floored at 1e-12.
    """
    spec = np.array([(n, i, j, 1 if angle else 0) for n, (i, j, _, _, angle) in enumerate(rows)],
                    dtype=np.int64).reshape(-1, 4)  # fmt: skip
    values = _floats(r[2] for r in rows)
    var = _floats(r[3] for r in rows)
    return kernels().update(s, p, values, var, spec, float(gate))


def nees_kernel(e: Array, p: Array) -> float:
    """``e^T P^-1 e`` by the Cholesky factor of the leading ``len(e)`` block of ``p`` (compiled,
    :func:`kernels`); -1.0 if that block is not numerically positive definite (a pivot <= 1e-300 or
    not finite), for the caller's least-squares fallback."""
    n = e.shape[0]
    lo = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = p[i, j]
            for m in range(j):
                acc -= lo[i, m] * lo[j, m]
            if i == j:
                if not acc > 1e-300:
                    return -1.0
                lo[i, i] = math.sqrt(acc)
            else:
                lo[i, j] = acc / lo[j, j]
    total = 0.0
    y = np.zeros(n)
    for i in range(n):  # L y = e; then e^T P^-1 e = |y|^2
        acc = e[i]
        for m in range(i):
            acc -= lo[i, m] * y[m]
        y[i] = acc / lo[i, i]
        total += y[i] * y[i]
    return total if math.isfinite(total) else -1.0


def _floats(v: Iterable[float]) -> tuple[float, ...]:
    return tuple([float(x) for x in v])


class Kernels(NamedTuple):
    """The filter's compiled kernels (the module's functions, compiled by numba; without numba the
    functions themselves) and how a vehicle model is passed to them."""

    predict: Callable[..., tuple[Array, Array, bool]]
    update: Callable[..., tuple[Array, Array, float, bool]]
    nees: Callable[[Array, Array], float]
    output: Callable[..., tuple[tuple[float, ...], Array]]
    consts: Callable[[VehicleParams], Any]
    dispatchers: tuple[Any, ...]


_KERNELS = ("_kinematic_rhs", "process_jacobian", "predict_kernel", "update_kernel", "nees_kernel",
            "output_kernel")
_kernels: Kernels | None = None


def _warm(d: dict[str, Any]) -> None:
    """Every signature the filter calls the kernels with: the 5-DOF models, both process models, the
    readings of 1, 2 and 3 values (depth; the AHRS's blocks take its 4)."""
    from auv_sync_ros.core.jit import VehicleConsts

    s, p, q = np.zeros(N), np.eye(N), np.eye(N)
    model = VehicleConsts((1.0,) * 5, (1.0,) * 5, (1.0,) * 5, (1.0,) * 5, 1.0, 1.0)
    for aided in (True, False):
        d["predict_kernel"](s, p, (0.0,) * 5, model, 0.01, q, aided)
    spec = np.zeros((1, 4), dtype=np.int64)
    for n in (1, 3, 4):
        d["update_kernel"](s, p, (0.0,) * n, (1.0,) * n, spec, 1.0)
    d["nees_kernel"](np.zeros(10), p)
    d["output_kernel"](np.zeros(N), np.zeros((N, N)), s, s, p, p, 0.5)


def kernels() -> Kernels:
    """The filter's kernels, compiled (or loaded from the disk cache) at the first call in a process,
    under the cache's lock (``docs/navigation.md``, "Speed")."""
    global _kernels
    if _kernels is None:
        import sys

        from auv_sync_ros.core import jit, vehicle
        from auv_sync_ros.core.navigation import sensors

        mods = {vehicle: ("body_rhs", "rk4_step"), sensors: ("wrap",), sys.modules[__name__]: _KERNELS}
        d = jit.compiled_kernels("navigation", mods, ("rk4_step",), _warm)
        compiled = hasattr(d["predict_kernel"], "py_func")
        consts = jit.VehicleConsts.of if compiled else (lambda m: m)
        _kernels = Kernels(d["predict_kernel"], d["update_kernel"], d["nees_kernel"], d["output_kernel"],
                           consts, tuple(d.values()))  # fmt: skip
    return _kernels


# -- the filter ---------------------------------------------------------------------------------


class Estimate(NamedTuple):
    """The filter's output at one sample: the 10-state the controller is fed and the covariance."""

    x: tuple[float, ...]
    """(x, y, z, theta, psi, u, v, w, q, r): NED pose (psi unwrapped), FRD body velocity."""
    cov: Array
    """14 x 14 covariance of the estimate (after the 10-state: the gyro biases, the AHRS's errors): the
    filter's, plus that of the corrections held back by the output lag; do not modify (without the
    lag it is the filter's own array)."""


@dataclass
class Counts:
    """Per input: readings received, fused, rejected by the gate, refused as invalid, too old."""

    received: int = 0
    fused: int = 0
    rejected: int = 0
    refused: int = 0
    too_old: int = 0
    last_k: int = -1
    """Sample of the last reading received (valid or not), -1 before the first."""


class FrameFix(NamedTuple):
    """A relative fix in AUV-M's frame: AUV-S's position (NED, m) at sample ``k``, AUV-M's estimate
    then plus the relative fix, with the fix's variances; ``entry``: on the first fix, AUV-M's
    position covariance of that instant (masked to the fused axes), added to AUV-S's covariance
    before the fix is fused: AUV-S's absolute estimate, re-read in AUV-M's frame, is uncertain by
    that frame's own error too."""

    k: int
    x: float
    y: float
    z: float
    var: tuple[float, float, float]
    entry: Array | None = None


Fix = UsblReading | FrameFix


@dataclass
class _Record:
    k: int
    u: tuple[float, ...]
    readings: Readings
    delayed: list[tuple[str, Fix]]
    s: Array
    p: Array
    shift: tuple[float, float, float, float] | None = None
    """AUV-M's frame's own move over the sample (relative navigation: x y z, psi), added to the
    predicted position and heading."""


class Estimator:
    """One vehicle's EKF over the readings of its :class:`~.sensors.SensorSuite`.

    Parameters
    ----------
    params : EstimatorParams
    model : VehicleParams
        The vehicle's own model (the controller's copy: mismatch applied).
    dt : float
        Controller sample period (s); the filter outputs at every sample.
    x0 : 10 floats
        Initial estimate (the vehicle's start state).
    inputs : sequence of str
        The inputs (:data:`SENSORS`) the vehicle has: only those are expected (``silent``); by
        default its own sensors' (the relative fix, ``pose2``, needs :meth:`reference` too).
    """

    def __init__(self, params: EstimatorParams, model: VehicleParams, dt: float, x0: Sequence[float],
                 inputs: Sequence[str] = SENSORS[:4]) -> None:  # fmt: skip
        self.params = params
        self.model = model
        self.dt = dt
        self.aided = params.model_aided
        self.q = np.diag(np.array(params.process_noise_covariance, dtype=float))
        self.s = np.zeros(N)
        self.s[:10] = x0
        self.p = np.diag(np.array(params.initial_estimate_covariance, dtype=float))
        self.k = -1
        self.counts = {s: Counts() for s in SENSORS}
        self.history: deque[_Record] = deque(maxlen=max(1, round(params.history_length / dt)) + 1)
        self.gates = {
            "imu0_pose": params.imu0_pose_rejection_threshold,
            "imu0_twist": params.imu0_twist_rejection_threshold,
            "twist0": params.twist0_rejection_threshold, "pose0": params.pose0_rejection_threshold,
            "pose1": params.pose1_rejection_threshold, "pose2": params.pose2_rejection_threshold,
        }  # fmt: skip
        self.fused = {s: params.fused(s) if s in inputs else () for s in SENSORS}
        self._blocks = {
            sensor: [(float(self.gates[g]), np.array([(f, i, j, int(a)) for f, i, j, a in rows],
                                                     dtype=np.int64))
                     for g, rows in _blocks(sensor, self.fused[sensor], params) if rows]
            for sensor in SENSORS
        }  # fmt: skip
        k = kernels()
        self._kpredict, self._kupdate, self._koutput = k.predict, k.update, k.output
        self._consts = k.consts(model)
        self._dt = float(dt)
        self._refs: dict[int, tuple[tuple[float, ...], tuple[float, ...], Array, float]] = {}
        self._keep: int = self.history.maxlen or 1
        # Only the axes the relative fix is fused on are in AUV-M's frame (the others stay absolute).
        axes = np.array([n in self.fused["pose2"] for n in ("x", "y", "z")], dtype=float)
        self._axes = tuple(axes.tolist())
        self._frame_mask = np.outer(axes, axes)
        self._framed = False  # a relative fix was fused: the position is in AUV-M's frame from then on
        self._frame = np.zeros((3, 3))  # AUV-M's position covariance (the frame's uncertainty)
        # ... and its heading's: AUV-S, whose fixes are AUV-M's estimate plus the relative fix, sees
        # AUV-M's heading error as its own (AUV-M's track, drifting with it, is AUV-S's), and keeps it
        # when both move alike: its heading is AUV-M's frame's (measured: mean (e/sigma)^2 of psi 24
        # without this term, the AHRS's 1 deg error correlated over 10 s).
        self._frame_yaw = 0.0
        self._yaw_framed = bool(axes[0] or axes[1])
        self._shift_mask = (*self._axes, 1.0 if self._yaw_framed else 0.0)  # x y z, psi
        tau = params.output_time_constant
        self._a = None if tau == 0.0 else 1.0 - dt / tau
        self._held = np.zeros(N)  # the corrections not yet published (_output)
        self._held_cov = np.zeros((N, N))

    # -- per sample ---------------------------------------------------------------------------

    def step(self, k: int, readings: Readings, u: Sequence[float]) -> Estimate:
        """The estimate at sample k from the readings delivered at k.

        ``u`` is the body wrench the vehicle commanded over ``[t_k-1, t_k)`` (ignored at k = 0 and
        when not model-aided). Call for k = 0, 1, 2, ... in order.
        """
        if k != self.k + 1:
            raise ValueError(f"estimator stepped at k = {k}, expected {self.k + 1}")
        u = _floats(u)
        late: list[tuple[str, Fix]] = []
        usbl = readings.usbl
        if usbl is not None and usbl.k != k:
            readings = readings._replace(usbl=None)
            late.append(("pose1", usbl))
        if readings.relative is not None:  # fused as a delayed fix, even of stamp k (the last record)
            fix = self._referenced(readings.relative, k)
            readings = readings._replace(relative=None)
            if fix is not None:
                late.append(("pose2", fix))
        shift = self._shift(k) if self._framed else None
        if k > 0:
            self.s, self.p = self._predict(self.s, self.p, u, shift)
        s_pred, p_pred = self.s, self.p
        self.k = k
        self._fuse(readings, k, count=True)
        self.history.append(_Record(k, u, readings, [], self.s, self.p, shift))
        for sensor, f in late:
            self._delayed(sensor, f, k)
        x, cov = self._output(k, s_pred, p_pred)
        if not self._framed:
            return Estimate(x, cov)
        ref = self._refs.get(k)
        if ref is not None:
            self._frame = ref[2] * self._frame_mask
            self._frame_yaw = ref[3] if self._yaw_framed else 0.0
        cov = cov.copy()
        cov[:3, :3] += self._frame
        cov[4, 4] += self._frame_yaw
        return Estimate(x, cov)

    def _output(self, k: int, s_pred: Array, p_pred: Array) -> tuple[tuple[float, ...], Array]:
        """The published estimate: the filter's state less the part of its corrections still held
        back, ``h_k = a (h_k-1 + s_k - s_k^-)``, ``a = 1 - dt / output_time_constant``, and its
        covariance ``P_k + H_k``, ``H_k = a^2 (H_k-1 + P_k^- - P_k)``.

        Why: the paper's law has a loop gain of ``lambda dt = 1.25`` near s = 0 (equations note §8),
        so each correction, a step of the state, is a step of tau that rings out with alternating
        sign (measured on ``navigation``: TV(tau_x) 160 with the filter's state, 8 through this lag
        of 0.25 s). A correction is a function of its innovation; the filter's error is orthogonal
        to every innovation so far, so the output's error is the sum of two uncorrelated errors
        and its covariance the sum of theirs; the correction's covariance is the covariance it
        removed, ``P^- - P``. AUV-M's frame shift (relative navigation) is prediction here, not
        correction: AUV-M's output already passed it through this lag, once."""
        if self._a is None:
            return tuple(self.s[:10].tolist()), self.p
        a = self._a if k else 0.0  # the first estimate is published as it is: nothing held
        return self._koutput(self._held, self._held_cov, self.s, s_pred, self.p, p_pred, a)

    def reference(self, k: int, estimate: Sequence[float], cov: Any, yaw_var: float = 0.0) -> None:
        """AUV-M's estimate at sample k (its 10-state, the 3 x 3 covariance of its position, the
        variance of its heading): the frame AUV-S's relative fixes of instant k are fused in and its
        position and heading are kept in. Give it before stepping to k (any order)."""
        e = _floats(estimate[:10])
        v = _kinematic_rhs(0.0, e, (), self.model)
        self._refs[k] = ((e[0], e[1], e[2], e[4]), (v[0], v[1], v[2], v[4]),
                         np.array(cov, dtype=float).reshape(3, 3), float(yaw_var))  # fmt: skip
        keep = self._keep
        if len(self._refs) > 2 * keep:  # older than the history: a fix of then is refused anyway
            for j in [j for j in self._refs if j < self.k - keep]:
                del self._refs[j]

    def silent(self, k: int) -> list[str]:
        """The inputs configured to fuse something, silent longer than ``sensor_timeout`` at k."""
        limit = self.params.sensor_timeout / self.dt
        return [s for s in SENSORS if self.fused[s] and k - max(self.counts[s].last_k, 0) > limit]

    # -- internals ----------------------------------------------------------------------------

    def _predict(
        self, s: Array, p: Array, u: tuple[float, ...], shift: tuple[float, float, float, float] | None = None
    ) -> tuple[Array, Array]:
        sn, pn, ok = self._kpredict(s, p, u, self._consts, self._dt, self.q, self.aided)
        if not ok:
            raise ModelError(f"{self.model.name} estimator: the predicted state left the model's domain "
                             "(diverged)")  # fmt: skip
        if shift is not None:
            sn[0] += shift[0]
            sn[1] += shift[1]
            sn[2] += shift[2]
            sn[4] += shift[3]
        return sn, pn

    def has_reference(self, k: int) -> bool:
        """Whether AUV-M's estimate of sample k was given (:meth:`reference`)."""
        return k in self._refs

    @property
    def relative(self) -> bool:
        """Whether the filter fuses a relative fix (``pose2``): it then wants AUV-M's estimates."""
        return bool(self.fused["pose2"])

    def _referenced(self, rel: RelativeReading, k: int) -> FrameFix | None:
        """The relative fix as a fix of AUV-S in AUV-M's frame (AUV-M's estimate of its instant
        added), or None, counted as refused, when that estimate was not given.

        The first one enters the frame (:class:`FrameFix` ``entry``): without the frame's own
        covariance added, AUV-S, sure of its absolute start to 0.1 m, gated out every fix of runs
        whose two start errors differed by 0.43 m (measured: 2 of 200 campaign runs, steady
        |E1|_x 0.45 and 0.30 m)."""
        ref = self._refs.get(rel.k)
        if ref is None:
            c = self.counts["pose2"]
            c.received += 1
            c.last_k = k
            c.refused += 1
            return None
        (mx, my, mz, _), _, cov, _ = ref
        entry = None if self._framed else cov * self._frame_mask
        self._framed = True
        return FrameFix(rel.k, mx + rel.x, my + rel.y, mz + rel.z, rel.var, entry)

    def _shift(self, k: int) -> tuple[float, float, float, float] | None:
        """How far AUV-M's frame moved over ``[t_k-1, t_k]`` beyond AUV-M's own motion: its estimate's
        step less the trapezoid of its estimated velocity, ``p_M(k) - p_M(k-1) - (v_M(k-1) + v_M(k)) dt / 2``
        (AUV-M's corrections: its fixes, their re-fusion), and the same of its heading,
        ``psi_M(k) - psi_M(k-1) - (psi_dot_M(k-1) + psi_dot_M(k)) dt / 2``; or None without both
        estimates.

        AUV-S's position is kept in that frame: shifted with it, so a correction of AUV-M's estimate
        moves AUV-S's at the same sample and the difference the controller regulates does not jump
        (measured on ``navigation``: without it, OSM-ADP's TV(tau_x) 411 and AUV-S gating out the fixes
        of a frame that converged away from it, steady |E1|_x 0.066 m on seed 1). What the shift
        leaves out is AUV-M's velocity error integrated over a sample, ~1e-6 m.

        The heading's shift is the same argument for E2: AUV-S's heading is AUV-M's frame's (see
        ``_frame_yaw``), so a correction of AUV-M's heading turns AUV-S's with it and the two earth
        velocities the controller differences stay in one frame (measured on ``navigation``, the
        AHRS's error correlated over 10 s: without it, steady |E1|_x 0.0125 m); AUV-S's AHRS error
        state takes up the difference. The frame's turn about AUV-M also moves AUV-S by the turn
        times their distance, left out: at docking range the distance is what the controller
        drives to zero."""
        a, b = self._refs.get(k - 1), self._refs.get(k)
        if a is None or b is None:
            return None
        h = 0.5 * self.dt
        (p0, v0, _, _), (p1, v1, _, _) = a, b
        m = self._shift_mask
        d = [m[i] * (p1[i] - p0[i] - h * (v0[i] + v1[i])) for i in range(4)]
        # AUV-M's heading comes wrapped from a quaternion in the graph (unwrapped offline): a step
        # across +-pi is a turn of the difference less 2 pi, not of 2 pi. Not wrap(): it rounds
        # every step, and offline, where no step crosses, the figures would move in the last bit.
        if d[3] > math.pi:
            d[3] -= 2.0 * math.pi
        elif d[3] < -math.pi:
            d[3] += 2.0 * math.pi
        return d[0], d[1], d[2], d[3]

    def _delayed(self, sensor: str, fix: Fix, k: int) -> None:
        c = self.counts[sensor]
        first = self.history[0].k
        if fix.k < first or fix.k > k:
            c.received += 1
            c.last_k = k
            c.too_old += 1
            return
        i = fix.k - first
        rec = self.history[i]
        rec.delayed.append((sensor, fix))
        s, p = rec.s, rec.p
        s, p = self._fuse_fix(sensor, fix, s, p, count=True, at=k)
        rec.s, rec.p = s, p
        for j in range(i + 1, len(self.history)):
            r = self.history[j]
            s, p = self._predict(s, p, r.u, r.shift)
            s, p = self._apply(r.readings, s, p, count=False)
            for name, d in r.delayed:
                s, p = self._fuse_fix(name, d, s, p, count=False, at=k)
            r.s, r.p = s, p
        self.s, self.p = s, p

    def _fuse(self, readings: Readings, k: int, count: bool) -> None:
        self.s, self.p = self._apply(readings, self.s, self.p, count, k)

    def _apply(self, rd: Readings, s: Array, p: Array, count: bool, k: int = -1) -> tuple[Array, Array]:
        if rd.imu is not None:
            m = rd.imu
            ok = (abs(m.pitch) < THETA_LIMIT and abs(m.yaw) <= MAX_ANGLE
                  and max(abs(m.q), abs(m.r)) <= MAX_RATE)  # fmt: skip
            s, p = self._reading("imu0", (m.pitch, m.yaw, m.q, m.r), m.var, ok, s, p, count, k)
        if rd.dvl is not None:
            d = rd.dvl
            ok = max(abs(d.u), abs(d.v), abs(d.w)) <= MAX_SPEED
            s, p = self._reading("twist0", (d.u, d.v, d.w), d.var, ok, s, p, count, k)
        if rd.depth is not None:
            lo, hi = DEPTH_RANGE
            z = rd.depth.z
            s, p = self._reading("pose0", (z,), (rd.depth.var,), lo <= z <= hi, s, p, count, k)
        if rd.usbl is not None:
            s, p = self._fuse_fix("pose1", rd.usbl, s, p, count, k)
        return s, p

    def _fuse_fix(self, sensor: str, m: Fix, s: Array, p: Array, count: bool, at: int) -> tuple[Array, Array]:
        ok = max(abs(m.x), abs(m.y), abs(m.z)) <= MAX_POSITION
        if isinstance(m, FrameFix) and m.entry is not None:  # entering AUV-M's frame
            p = p.copy()
            p[:3, :3] += m.entry
        return self._reading(sensor, (m.x, m.y, m.z), m.var, ok, s, p, count, at)

    def _reading(self, sensor: str, values: Sequence[float], var: Sequence[float], plausible: bool, s: Array,
                 p: Array, count: bool, k: int) -> tuple[Array, Array]:  # fmt: skip
        """Fuse one reading of ``sensor`` block by block (its configured variables), or refuse it:
        NaN/Inf, a negative variance or an implausible value (``plausible`` False). Variances are
        floored at 1e-12 (a zero covariance would make the filter certain)."""
        valid = plausible and math.isfinite(sum(values)) and math.isfinite(sum(var)) and min(var) >= 0.0
        c = self.counts[sensor]
        if count:
            c.received += 1
            c.last_k = k
            if not valid:
                c.refused += 1
        if not valid:
            return s, p
        values, var = _floats(values), _floats(var)
        for gate, spec in self._blocks[sensor]:
            s2, p2, _, ok = self._kupdate(s, p, values, var, spec, gate)
            if count:
                if ok:
                    c.fused += 1
                else:
                    c.rejected += 1
            s, p = s2, p2
        return s, p


_READING = {
    "imu0": (("pitch", 0, 3, 12, False), ("yaw", 1, 4, 13, True), ("vpitch", 2, 8, 10, False),
             ("vyaw", 3, 9, 11, False)),
    "twist0": (("vx", 0, 5, -1, False), ("vy", 1, 6, -1, False), ("vz", 2, 7, -1, False)),
    "pose0": (("z", 0, 2, -1, False),),
    "pose1": (("x", 0, 0, -1, False), ("y", 1, 1, -1, False), ("z", 2, 2, -1, False)),
    "pose2": (("x", 0, 0, -1, False), ("y", 1, 1, -1, False), ("z", 2, 2, -1, False)),
}  # fmt: skip
"""Per input: variable, its index in the reading's values, the state index (and the gyro bias's or the
AHRS error's), angle."""


def _blocks(
    sensor: str, fused: tuple[str, ...], params: EstimatorParams
) -> list[tuple[str, list[tuple[int, int, int, bool]]]]:
    """The gated blocks of an input: (gate name, [(value index, i, j, angle)]) of the fused variables;
    the AHRS has two (attitude, rates), as robot_localization gates imu0's pose and twist apart."""
    spec = [(f, i, j, a) for n, f, i, j, a in _READING[sensor] if n in fused]
    if sensor == "imu0":
        return [
            ("imu0_pose", [r for r in spec if r[1] in (3, 4)]),
            ("imu0_twist", [r for r in spec if r[1] in (8, 9)]),
        ]
    return [(sensor, spec)]


def check_estimator(params: EstimatorParams, sensors: VehicleSensors, dt: float) -> None:
    """ConfigError (naming the key) if the filter cannot work with these sensors at this rate:
    ``frequency`` other than ``1/dt``, ``output_time_constant`` inside (0, dt), ``history_length``
    shorter than the USBL's latency, or no sensor enabled."""
    key = f"{params.name}." if params.name else ""
    tau = params.output_time_constant
    if 0.0 < tau < dt:
        raise ConfigError(f"{key}output_time_constant", f"must be 0 (off) or >= the sample period "
                          f"{dt:g} s, got {tau:g}")  # fmt: skip
    if abs(params.frequency * dt - 1.0) > 1e-9:
        raise ConfigError(f"{key}frequency", f"must be the controller rate 1/dt = {1.0 / dt:g} Hz, got "
                          f"{params.frequency:g}")  # fmt: skip
    for name, fix in (("USBL", sensors.usbl), ("relative fix", sensors.relative)):
        if fix.enabled and params.history_length + 1e-12 < fix.latency:
            raise ConfigError(f"{key}history_length", f"must be >= the {name} latency ({fix.latency:g} s) "
                              f"so delayed fixes can be re-fused, got {params.history_length:g}")  # fmt: skip
    if not sensors.on:
        raise ConfigError("navigation.mode", "estimator needs a sensor of each vehicle enabled "
                          "(sensors.<vehicle>.<sensor>.enabled)")  # fmt: skip


def make_estimator(
    params: EstimatorParams, sensors: VehicleSensors, model: VehicleParams, dt: float, x0: Sequence[float]
) -> Estimator:
    """The :class:`Estimator` of one vehicle, after :func:`check_estimator`."""
    check_estimator(params, sensors, dt)
    on = (sensors.imu.enabled, sensors.dvl.enabled, sensors.depth.enabled, sensors.usbl.enabled,
          sensors.relative.enabled)  # fmt: skip
    return Estimator(params, model, dt, x0, [s for s, e in zip(SENSORS, on, strict=True) if e])
