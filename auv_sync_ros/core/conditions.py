"""Sea conditions beyond the paper: current, waves, sensor noise, thruster lag, model mismatch.

Every condition is a value object whose fields are scenario keys (``param(...)``, checked by
:func:`~auv_sync_ros.core.schema.validate`); all are off by default, so the paper's scenario is
unchanged. Per vehicle, :class:`Sea` turns them into what one plant needs at sample k:

* the **current** ``v_c`` (NED, m/s), the same ocean for both vehicles: a constant part plus a
  first-order Gauss–Markov speed, discretised exactly per sample (equations note §7, Fossen,
  *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., §8.3)::

      V[k] = V0 + e[k],   e[k+1] = exp(-dt/T_c) e[k] + sigma_V sqrt(1 - exp(-2 dt/T_c)) n[k]

  (``sigma_V`` the stationary std, ``T_c = 1/mu_c``), limited to ``[0, max_speed]``; it enters the
  plant through ``nu_r = nu - nu_c`` (:func:`~auv_sync_ros.core.vehicle.plant_step`);
* the **wave wrench** (body, N / N·m): per DOF ``A sin(2 pi t_k / T + phi)`` plus a band-limited
  random part with the spectrum of Fossen's linear wave-response model (Handbook §8.2)
  ``h(s) = K s / (s^2 + 2 lambda w0 s + w0^2)`` (a sum of harmonics, :class:`_WaveSeries`),
  held over the sample like the command;
* the **thruster lag** (slave): ``tau_a_dot = (tau_c - tau_a) / T`` per DOF after the saturation;
  the plant receives the exact mean of ``tau_a`` over the sample (the impulse of the lagged wrench
  is exact under the zero-order-hold command), and the lag state is the plant's;
* the **odometry noise**: ``y = x + bias + std n`` per pose (NED) and body-velocity component.

Randomness is a pure function of ``(seed, stream, k)``: blocks of :data:`BLOCK` samples drawn
from ``PCG64(SeedSequence([seed, stream, block]))``, so the plant node and ``simulate()`` draw the
same numbers in any process, in any order of calls. Model mismatch (:class:`Mismatch`) is not a
plant effect: :meth:`ModelFactors.apply` builds the controller's model of a vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.vehicle import State, Vec5, VehicleParams, plant_step
from auv_sync_ros.errors import ConfigError

_WRENCH = "N, N, N, N m, N m"
_POSE = "m, m, m, rad, rad"
_TWIST = "m/s, m/s, m/s, rad/s, rad/s"
_ZERO5 = (0.0,) * 5
_ONE5 = (1.0,) * 5

BLOCK = 1024
"""Samples per random block: one generator per block keeps the per-sample cost at a list index."""

STREAM_CURRENT, STREAM_WAVES, STREAM_NOISE, STREAM_WHITE = 0, 1, 3, 5
"""Stream ids (``+ 0`` master, ``+ 1`` slave for waves, noise and the white wrench); the current is
one stream."""

_ROLE = {"master": 0, "slave": 1}


@dataclass(frozen=True)
class Current:
    """Ocean current in NED (equations note §7): constant part plus a Gauss–Markov speed."""

    speed: float = param(0.0, "mean horizontal current speed V0", unit="m/s", lo=0.0, hi=5.0, read_only=True)
    direction: float = param(
        0.0, "direction the current flows towards, beta_c, from north (x) towards east (y)", unit="rad",
        lo=-2 * math.pi, hi=2 * math.pi, read_only=True,
    )  # fmt: skip
    vertical: float = param(0.0, "vertical current w_c (NED: positive down)", unit="m/s", lo=-1.0, hi=1.0,
                            read_only=True)  # fmt: skip
    variation: float = param(
        0.0, "stationary std sigma_V of the first-order Gauss-Markov variation of the speed", unit="m/s",
        lo=0.0, hi=2.0, read_only=True,
    )  # fmt: skip
    time_constant: float = param(
        300.0, "correlation time T_c = 1/mu_c of the Gauss-Markov speed", unit="s", lo=0.0, lo_open=True,
        hi=1e6, read_only=True,
    )  # fmt: skip
    max_speed: float = param(2.0, "limit V_max of the speed (V is also kept >= 0)", unit="m/s", lo=0.0,
                             hi=5.0, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "current.")
        if self.speed > self.max_speed:
            raise ConfigError(
                "current.speed", f"must be <= current.max_speed ({self.max_speed:g}), got {self.speed:g}"
            )

    @property
    def on(self) -> bool:
        return self.speed > 0.0 or self.vertical != 0.0 or self.variation > 0.0


@dataclass(frozen=True)
class WaveForcing:
    """Wave-like body wrench on one vehicle: periodic per DOF plus an optional random part."""

    name: str = field(default="", compare=False)
    """Key prefix of error messages (``waves.slave``), like VehicleParams.name."""


    amplitude: Vec5 = param(_ZERO5, "amplitude A of the periodic wrench per DOF", unit=_WRENCH, lo=0.0,
                            hi=1e5, read_only=True)  # fmt: skip
    period: Vec5 = param((8.0,) * 5, "period T of the periodic wrench per DOF", unit="s", lo=0.1, hi=1000.0,
                         read_only=True)  # fmt: skip
    phase: Vec5 = param(_ZERO5, "phase phi of the periodic wrench per DOF", unit="rad", lo=-2 * math.pi,
                        hi=2 * math.pi, read_only=True)  # fmt: skip
    random_std: Vec5 = param(
        _ZERO5, "stationary std of the band-limited random wrench per DOF (0: none)", unit=_WRENCH, lo=0.0,
        hi=1e5, read_only=True,
    )  # fmt: skip
    random_period: float = param(8.0, "peak period 2 pi / w0 of the random wrench", unit="s", lo=0.5,
                                 hi=100.0, read_only=True)  # fmt: skip
    random_damping: float = param(
        0.1, "damping ratio lambda of the random wrench's spectrum (small: narrow band)", unit="1", lo=0.01,
        hi=0.99, read_only=True,
    )  # fmt: skip
    white_density: Vec5 = param(
        _ZERO5, "two-sided spectral density S of a white body wrench per DOF: the forcing no model has "
        "(turbulence, unmodelled hydrodynamics); held per sample with std S / sqrt(dt). A navigation "
        "filter with Q = (S / m_ii)^2 on the body velocity is then consistent (docs/navigation.md)",
        unit="N/sqrt(Hz), N/sqrt(Hz), N/sqrt(Hz), N m/sqrt(Hz), N m/sqrt(Hz)", lo=0.0, hi=1e4, read_only=True,
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")

    @property
    def on(self) -> bool:
        return any(self.amplitude) or any(self.random_std) or any(self.white_density)


@dataclass(frozen=True)
class Waves:
    """Wave forcing of each vehicle (``waves.master.*``, ``waves.slave.*``)."""

    master: WaveForcing = field(default_factory=lambda: WaveForcing(name="waves.master"))
    slave: WaveForcing = field(default_factory=lambda: WaveForcing(name="waves.slave"))


@dataclass(frozen=True)
class OdometryNoise:
    """Gaussian noise and constant bias on one vehicle's odometry (pose NED, body velocity)."""

    name: str = field(default="", compare=False)
    """Key prefix of error messages (``waves.slave``), like VehicleParams.name."""


    pose_std: Vec5 = param(_ZERO5, "noise std of x y z theta psi", unit=_POSE, lo=0.0, hi=100.0,
                           read_only=True)  # fmt: skip
    pose_bias: Vec5 = param(_ZERO5, "constant bias of x y z theta psi", unit=_POSE, lo=-100.0, hi=100.0,
                            read_only=True)  # fmt: skip
    twist_std: Vec5 = param(_ZERO5, "noise std of u v w q r", unit=_TWIST, lo=0.0, hi=100.0, read_only=True)
    twist_bias: Vec5 = param(_ZERO5, "constant bias of u v w q r", unit=_TWIST, lo=-100.0, hi=100.0,
                             read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")

    @property
    def on(self) -> bool:
        return any(self.pose_std) or any(self.pose_bias) or any(self.twist_std) or any(self.twist_bias)


@dataclass(frozen=True)
class SensorNoise:
    """Odometry noise of each vehicle (``noise.master.*``, ``noise.slave.*``)."""

    master: OdometryNoise = field(default_factory=lambda: OdometryNoise(name="noise.master"))
    slave: OdometryNoise = field(default_factory=lambda: OdometryNoise(name="noise.slave"))


@dataclass(frozen=True)
class ModelFactors:
    """The controller's model of one vehicle = the plant's parameters times these factors."""

    name: str = field(default="", compare=False)
    """Key prefix of error messages (``waves.slave``), like VehicleParams.name."""


    inertia: Vec5 = param(_ONE5, "factor on m11..m55 (mass with added mass)", unit="1", lo=0.0, lo_open=True,
                          hi=100.0, read_only=True)  # fmt: skip
    damping: Vec5 = param(_ONE5, "factor on the linear and quadratic damping per DOF", unit="1", lo=0.0,
                          lo_open=True, hi=100.0, read_only=True)  # fmt: skip
    bg: float = param(1.0, "factor on BG", unit="1", lo=0.0, lo_open=True, hi=100.0, read_only=True)

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")

    @property
    def on(self) -> bool:
        return self.inertia != _ONE5 or self.damping != _ONE5 or self.bg != 1.0

    def apply(self, p: VehicleParams) -> VehicleParams:
        """``p`` with the factors applied (``p`` itself when they are all 1)."""
        if not self.on:
            return p
        return replace(
            p,
            inertia=_times(p.inertia, self.inertia),
            linear_damping=_times(p.linear_damping, self.damping),
            quadratic_damping=_times(p.quadratic_damping, self.damping),
            bg=p.bg * self.bg,
        )


def _times(a: Vec5, b: Vec5) -> Vec5:
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3], a[4] * b[4])


@dataclass(frozen=True)
class Mismatch:
    """Model mismatch of the controller (``mismatch.master.*``, ``mismatch.slave.*``)."""

    master: ModelFactors = field(default_factory=lambda: ModelFactors(name="mismatch.master"))
    slave: ModelFactors = field(default_factory=lambda: ModelFactors(name="mismatch.slave"))


@dataclass(frozen=True)
class ThrusterLag:
    """First-order lag of AUV-S's thrusters, after the saturation."""

    time_constant: Vec5 = param(_ZERO5, "time constant per DOF (0: no lag)", unit="s", lo=0.0, hi=10.0,
                                read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "thruster_lag.")

    @property
    def on(self) -> bool:
        return any(self.time_constant)


@dataclass(frozen=True)
class PlantConditions:
    """Everything one plant needs of the sea: what the plant node is built from."""

    role: str = "master"
    seed: int = 0
    current: Current = field(default_factory=Current)
    waves: WaveForcing = field(default_factory=WaveForcing)
    noise: OdometryNoise = field(default_factory=OdometryNoise)
    lag: ThrusterLag = field(default_factory=ThrusterLag)

    @property
    def on(self) -> bool:
        return self.current.on or self.waves.on or self.noise.on or self.lag.on


class _Normals:
    """Standard normals ``row(k)`` (``width`` floats) of stream ``(seed, stream)``, pure in k."""

    def __init__(self, seed: int, stream: int, width: int) -> None:
        self.key = (seed, stream)
        self.width = width
        self.block = -1
        self.rows: list[list[float]] = []

    def array(self, b: int) -> np.ndarray:
        """The normals of block ``b``: samples ``b BLOCK .. (b + 1) BLOCK - 1``, shape (BLOCK, width)."""
        seq = np.random.SeedSequence([self.key[0], self.key[1], b])
        return np.random.Generator(np.random.PCG64(seq)).standard_normal((BLOCK, self.width))

    def row(self, k: int) -> list[float]:
        b = k // BLOCK
        if b != self.block:
            self.rows = self.array(b).tolist()
            self.block = b
        return self.rows[k - b * BLOCK]


def _recursion(prev: np.ndarray, rate: complex, dt: float, d: np.ndarray) -> np.ndarray:
    """``z[j] = mu z[j-1] + d[j]`` for the rows j of ``d`` after ``z[-1] = prev``, ``mu = e^{rate dt}``.

    Vectorised as ``z[j] = mu^(j+1) (prev + sum_{m<=j} mu^-(m+1) d[m])`` with ``mu^j`` in closed
    form (no running product), in chunks over which ``|mu|^-j`` stays below e^10 (|mu| < 1).
    """
    chunk = max(1, min(len(d), int(10.0 / max(-rate.real * dt, 1e-300))))
    out = np.empty(d.shape, complex if isinstance(rate, complex) or np.iscomplexobj(d) else float)
    for a in range(0, len(d), chunk):
        m = min(chunk, len(d) - a)
        pw = np.exp(rate * dt * np.arange(1, m + 1)).reshape((m,) + (1,) * (d.ndim - 1))
        out[a : a + m] = pw * (prev + np.cumsum(d[a : a + m] / pw, axis=0))
        prev = out[a + m - 1]
    return out


def _gauss_markov(prev: Any, n: np.ndarray, sigma: Any, tc: float, dt: float, first: bool) -> np.ndarray:
    """One block of a stationary first-order Gauss-Markov series, rows of ``n`` (normals):
    ``e[k] = a e[k-1] + sigma sqrt(1 - a^2) n[k]``, ``a = exp(-dt / T_c)``, after ``e[-1] = prev``;
    ``first``: the block starts the series at its stationary law, ``e[0] = sigma n[0]`` (the
    variation is "in progress" at t = 0, not at rest). ``T_c = 0`` is white noise, ``sigma n``.
    ``sigma`` is a float or one per column of ``n``."""
    if tc == 0.0:
        return sigma * n
    a = math.exp(-dt / tc)
    d = sigma * math.sqrt(1.0 - a * a) * n
    if first:
        prev = sigma * n[0] / a
        d[0] = 0.0
    return _recursion(prev, -1.0 / tc, dt, d)


class _BlockSeries:
    """A sequential random series tabulated :data:`BLOCK` samples at a time: blocks are computed
    in order (the state carries over), and asking for an earlier block recomputes from block 0,
    so the value at k never depends on who asks or in which order."""

    def __init__(self) -> None:
        self.block = -1
        self.rows: list[Any] = []

    def at(self, k: int) -> Any:
        b = k // BLOCK
        if b != self.block:
            if b != self.block + 1:
                self.restart()
                for bb in range(b):
                    self.compute(bb)
            self.rows = self.compute(b)
            self.block = b
        return self.rows[k - b * BLOCK]

    def table(self, n: int) -> np.ndarray:
        """Samples 0..n-1 as one array (blocks computed in order, then back to the start)."""
        self.restart()
        self.block = -1
        out = np.concatenate([self.block_array(b) for b in range(max(1, -(-n // BLOCK)))])[:n]
        self.restart()
        return out

    def restart(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def compute(self, b: int) -> list[Any]:
        return self.block_array(b).tolist()  # lists: indexed only, faster than numpy per sample

    def block_array(self, b: int) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError


class _CurrentSeries(_BlockSeries):
    """``v_c[k]`` (NED) of :class:`Current` at ``t_k = k dt``: the same for both vehicles.

    The speed's variation is a stationary first-order Gauss-Markov series of std sigma_V and
    correlation time T_c (:func:`_gauss_markov`).
    """

    def __init__(self, c: Current, seed: int, dt: float) -> None:
        super().__init__()
        self.c = c
        self.dt = dt
        self.normals = _Normals(seed, STREAM_CURRENT, 1)
        self.cos_b, self.sin_b = math.cos(c.direction), math.sin(c.direction)
        self.restart()

    def restart(self) -> None:
        self.e = 0.0

    def block_array(self, b: int) -> np.ndarray:
        n = self.normals.array(b)[:, 0]
        e = _gauss_markov(self.e, n, self.c.variation, self.c.time_constant, self.dt, b == 0)
        self.e = e[-1]
        v = np.clip(self.c.speed + e, 0.0, self.c.max_speed)
        return np.column_stack([v * self.cos_b, v * self.sin_b, np.full(BLOCK, self.c.vertical)])


class _WaveSeries(_BlockSeries):
    """Body wave wrench at ``t_k``: the periodic part plus Fossen's linear wave-response model.

    Random part per DOF (Handbook §8.2): ``x1' = x2``, ``x2' = -w0^2 x1 - 2 lambda w0 x2 + n``
    (``n`` unit white noise), ``y = K x2`` with ``K = std sqrt(4 lambda w0)`` (the stationary
    ``Var(x2)`` is ``1 / (4 lambda w0)``), discretised exactly: ``x[k+1] = Phi x[k] + L n[k]``,
    ``Phi = expm(A dt)``, ``L L^T = P - Phi P Phi^T`` with the stationary covariance ``P``; the
    start is drawn from ``P``. The DOFs share ``w0`` and ``lambda``, so the recursion runs in the
    modal coordinate ``z`` (``x = V z``, eigenvalue ``mu = e^{s dt}``, ``x2 = 2 Re(s z)``),
    a block of :data:`BLOCK` samples at a time in numpy: ``z[j] = mu^j (z0 + sum_{m<j} mu^-(m+1)
    d[m])``, in chunks short enough that ``|mu|^-j`` stays below e^10.

    White part per DOF: ``S / sqrt(dt) n[k]`` held over the sample (zero-order hold of white noise
    of two-sided density ``S``: the impulse over the sample has variance ``S^2 dt``), ``n`` from
    stream ``STREAM_WHITE + role``.
    """

    def __init__(self, w: WaveForcing, seed: int, stream: int, dt: float, white: int) -> None:
        super().__init__()
        self.dt = dt
        self.normals = _Normals(seed, stream, 10)
        self.white = [(i, s / math.sqrt(dt)) for i, s in enumerate(w.white_density) if s > 0.0]
        self.white_normals = _Normals(seed, white, 5) if self.white else None
        self.periodic = [(i, a, 2.0 * math.pi / T, ph) for i, (a, T, ph)
                         in enumerate(zip(w.amplitude, w.period, w.phase, strict=True)) if a]  # fmt: skip
        self.dofs = [i for i in range(5) if w.random_std[i] > 0.0]
        w0, lam = 2.0 * math.pi / w.random_period, w.random_damping
        s1 = complex(-lam * w0, w0 * math.sqrt(1.0 - lam * lam))
        self.s1 = s1
        self.mu = np.exp(s1 * dt)
        self.gain = np.array([w.random_std[i] * math.sqrt(4.0 * lam * w0) for i in self.dofs])
        # Phi and L from the real closed form, then into the modal coordinate z1 = (V^-1 x)[0],
        # V = [[1, 1], [s1, s2]] (companion-matrix eigenvectors), s2 = conj(s1).
        sg, wd = lam * w0, w0 * math.sqrt(1.0 - lam * lam)
        e, c, sn = math.exp(-sg * dt), math.cos(wd * dt), math.sin(wd * dt)
        f11, f12 = e * (c + sg / wd * sn), e * sn / wd
        f21, f22 = -e * w0 * w0 / wd * sn, e * (c - sg / wd * sn)
        p1, p2 = 1.0 / (4.0 * lam * w0**3), 1.0 / (4.0 * lam * w0)
        q11 = p1 - (f11 * f11 * p1 + f12 * f12 * p2)
        q12 = -(f11 * f21 * p1 + f12 * f22 * p2)
        q22 = p2 - (f21 * f21 * p1 + f22 * f22 * p2)
        l11 = math.sqrt(max(q11, 0.0))
        l21 = q12 / l11 if l11 > 0.0 else 0.0
        l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
        s2 = s1.conjugate()
        # (V^-1)[0] = [s2, -1] / (s2 - s1)
        r0, r1 = s2 / (s2 - s1), -1.0 / (s2 - s1)
        self.g_noise = (r0 * l11 + r1 * l21, r1 * l22)  # z1 input of (n1, n2)
        self.g_start = (r0 * math.sqrt(p1), r1 * math.sqrt(p2))  # z1 from the stationary draw
        self.restart()

    def restart(self) -> None:
        self.z = np.zeros(len(self.dofs), complex)  # z1 at the last sample computed

    def _random_block(self, b: int) -> np.ndarray:
        """(BLOCK, n_random_dofs) random wrench of block ``b`` (call in order: it keeps the state).

        ``z[k] = mu z[k-1] + d[k]`` with ``d[k]`` from the normals of sample k; ``z[0]`` is the
        stationary draw from sample 0's normals (as if ``z[-1] = z[0] / mu`` and ``d[0] = 0``).
        """
        n = self.normals.array(b)
        cols = np.array(self.dofs)
        d = self.g_noise[0] * n[:, 2 * cols] + self.g_noise[1] * n[:, 2 * cols + 1]  # (BLOCK, ndof)
        prev = self.z  # z at the sample before the block
        if b == 0:
            prev = (self.g_start[0] * n[0, 2 * cols] + self.g_start[1] * n[0, 2 * cols + 1]) / self.mu
            d[0] = 0.0
        out = _recursion(prev, self.s1, self.dt, d)
        self.z = out[-1]
        return np.asarray(2.0 * (self.s1 * out).real * self.gain)

    def block_array(self, b: int) -> np.ndarray:
        t = (b * BLOCK + np.arange(BLOCK)) * self.dt
        table = np.zeros((BLOCK, 5))
        for i, a, om, ph in self.periodic:
            table[:, i] = a * np.sin(om * t + ph)
        if self.dofs:
            table[:, self.dofs] += self._random_block(b)
        if self.white_normals is not None:
            n = self.white_normals.array(b)
            for i, s in self.white:
                table[:, i] += s * n[:, i]
        return table


class SeaTables(NamedTuple):
    """One plant's conditions over a whole mission (:meth:`Sea.tables`), as arrays and tuples."""

    current_on: bool
    current: np.ndarray
    """(n, 3) ``v_c[k]`` (NED, m/s)."""
    waves_on: bool
    waves: np.ndarray
    """(n, 5) body wave wrench at k."""
    noisy: bool
    normals: np.ndarray
    """(n+1, 10) the standard normals of the odometry at k."""
    bias: tuple[float, ...]
    std: tuple[float, ...]
    lagged: bool
    lag_e: tuple[float, ...]
    lag_f: tuple[float, ...]


class Sea:
    """The conditions of one plant, sample by sample: the one implementation of them that
    :func:`~auv_sync_ros.core.sim.simulate` and the plant node both call.

    Parameters
    ----------
    cond : PlantConditions
    dt : float
        Sample period (s).

    Notes
    -----
    :meth:`step` keeps the thruster-lag state: call it once per sample, in order (the plant node
    integrates each sample once). :meth:`measure` is pure in ``(k, x)``.
    """

    def __init__(self, cond: PlantConditions, dt: float) -> None:
        self.cond = cond
        self.dt = dt
        r = _ROLE[cond.role]
        self.current = _CurrentSeries(cond.current, cond.seed, dt) if cond.current.on else None
        self.waves = (_WaveSeries(cond.waves, cond.seed, STREAM_WAVES + r, dt, STREAM_WHITE + r)
                      if cond.waves.on else None)  # fmt: skip
        nz = cond.noise
        self.noisy = nz.on
        self._noise = _Normals(cond.seed, STREAM_NOISE + r, 10)
        self._std = tuple(nz.pose_std) + tuple(nz.twist_std)
        self._bias = tuple(nz.pose_bias) + tuple(nz.twist_bias)
        # Lag: tau_a[k+1] = c + (tau_a[k] - c) E, mean over the sample c + (tau_a[k] - c) F.
        tc = cond.lag.time_constant
        self.lagged = cond.lag.on
        self._lag_e = tuple(math.exp(-dt / T) if T > 0 else 0.0 for T in tc)
        self._lag_f = tuple(T / dt * (1.0 - math.exp(-dt / T)) if T > 0 else 0.0 for T in tc)
        self.tau_a: Vec5 = _ZERO5
        self.lag_k = 0

    def current_at(self, k: int) -> tuple[float, float, float] | None:
        """``v_c`` (NED, m/s) over ``[t_k, t_k+1)``, or None without current."""
        return None if self.current is None else self.current.at(k)

    def wave_wrench(self, k: int) -> Vec5:
        """Body wave wrench (N, N·m) over ``[t_k, t_k+1)``."""
        return _ZERO5 if self.waves is None else self.waves.at(k)

    def step(
        self, k: int, x: Sequence[float], u: Sequence[float], params: VehicleParams, substeps: int
    ) -> State:
        """The state at ``t_k+1`` from ``x`` at ``t_k`` under the commanded body wrench ``u``.

        Applies the thruster lag (advancing its state), adds the wave wrench and integrates with
        :func:`~auv_sync_ros.core.vehicle.plant_step` in the current of sample k.
        """
        if self.lagged:
            if k != self.lag_k:
                raise ValueError(f"thruster lag stepped at k = {k}, expected {self.lag_k}")
            u, self.tau_a = lag_step(u, self.tau_a, self._lag_e, self._lag_f)
            self.lag_k += 1
        if self.waves is not None:
            u = add_wrench(u, self.waves.at(k))
        return plant_step(k * self.dt, x, u, params, self.dt, substeps, self.current_at(k))

    def measure(self, k: int, x: Sequence[float]) -> State:
        """The odometry at ``t_k`` of the true state ``x``: ``x + bias + std n[k]``."""
        if not self.noisy:
            return tuple(x)
        return measured(x, self._bias, self._std, self._noise.row(k))

    def tables(self, n: int) -> SeaTables:
        """The whole mission's series of this plant, samples 0..n-1 (n..n for the odometry noise),
        tabulated from the same series objects :meth:`step` and :meth:`measure` read (for
        :mod:`auv_sync_ros.core.fast`; the lag state of :meth:`step` is not touched)."""
        empty = np.zeros((0, 5))
        cur = self.current.table(n) if self.current is not None else empty
        wav = self.waves.table(n) if self.waves is not None else empty
        nrm = empty
        if self.noisy:
            nb = n // BLOCK + 1
            nrm = np.concatenate([self._noise.array(b) for b in range(nb)])[: n + 1]
        return SeaTables(
            self.current is not None, cur.reshape(-1, 3), self.waves is not None, wav, self.noisy, nrm,
            self._bias, self._std, self.lagged, self._lag_e, self._lag_f,
        )  # fmt: skip

    def covariance(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Diagonal 6x6 pose and twist covariances (row-major, 36 floats each) of the odometry.

        The 5-DOF stds map to ROS's (x, y, z, roll, pitch, yaw) and (u, v, w, p, q, r): roll and p
        are exact (zero), pitch/yaw and q/r take theta/psi and q/r. The bias is not in them.
        """
        ps, ts = self.cond.noise.pose_std, self.cond.noise.twist_std
        pose = [0.0] * 36
        twist = [0.0] * 36
        for i, s in zip((0, 1, 2, 4, 5), ps, strict=True):
            pose[7 * i] = s * s
        for i, s in zip((0, 1, 2, 4, 5), ts, strict=True):
            twist[7 * i] = s * s
        return tuple(pose), tuple(twist)


def lag_step(
    u: Sequence[float], tau_a: Sequence[float], e: Sequence[float], f: Sequence[float]
) -> tuple[Vec5, Vec5]:
    """Thruster lag over one sample under the held command ``u``: ``(mean of tau_a, tau_a[k+1])``.

    ``tau_a[k+1] = u + (tau_a[k] - u) e`` and the mean ``u + (tau_a[k] - u) f`` per DOF, with
    ``e = exp(-dt/T)`` and ``f = T/dt (1 - exp(-dt/T))`` (both 0 where T = 0: no lag).
    """
    u0, u1, u2, u3, u4 = u
    a0, a1, a2, a3, a4 = tau_a
    e0, e1, e2, e3, e4 = e
    f0, f1, f2, f3, f4 = f
    return (
        (u0 + (a0 - u0) * f0, u1 + (a1 - u1) * f1, u2 + (a2 - u2) * f2, u3 + (a3 - u3) * f3,
         u4 + (a4 - u4) * f4),
        (u0 + (a0 - u0) * e0, u1 + (a1 - u1) * e1, u2 + (a2 - u2) * e2, u3 + (a3 - u3) * e3,
         u4 + (a4 - u4) * e4),
    )  # fmt: skip


def add_wrench(u: Sequence[float], w: Sequence[float]) -> Vec5:
    """``u + w``: the wave wrench added to the body input, held over the sample."""
    return (u[0] + w[0], u[1] + w[1], u[2] + w[2], u[3] + w[3], u[4] + w[4])


def measured(x: Sequence[float], bias: Sequence[float], std: Sequence[float], n: Sequence[float]) -> State:
    """The odometry ``x + bias + std n`` of the true state ``x`` (n: 10 standard normals)."""
    n0, n1, n2, n3, n4, n5, n6, n7, n8, n9 = n
    b0, b1, b2, b3, b4, b5, b6, b7, b8, b9 = bias
    s0, s1, s2, s3, s4, s5, s6, s7, s8, s9 = std
    return (x[0] + b0 + s0 * n0, x[1] + b1 + s1 * n1, x[2] + b2 + s2 * n2, x[3] + b3 + s3 * n3,
            x[4] + b4 + s4 * n4, x[5] + b5 + s5 * n5, x[6] + b6 + s6 * n6, x[7] + b7 + s7 * n7,
            x[8] + b8 + s8 * n8, x[9] + b9 + s9 * n9)  # fmt: skip


def make_sea(cond: PlantConditions, dt: float) -> Sea | None:
    """The :class:`Sea` of ``cond``, or None in calm, exact conditions (the nominal fast path)."""
    return Sea(cond, dt) if cond.on else None
