"""Navigation sensors of one vehicle: AHRS/IMU, DVL, pressure (depth), a USBL-class fix and (AUV-S)
a relative fix of itself against AUV-M.

Each sensor is a value object whose fields are scenario keys (``sensors.<vehicle>.<sensor>.*``,
``param(...)``); all are off by default, so every existing scenario is unchanged. Defaults are
the datasheet levels of ``docs/navigation.md`` (Xsens MTi-630-class AHRS, Nortek DVL1000 /
Teledyne Pathfinder-class DVL, Blue Robotics Bar30-class pressure sensor, Sonardyne
Micro-Ranger 2 / Evologics S2C-class USBL; for the relative fix an inverted USBL at docking range of
the same class).

Sampling: every sensor samples on the controller's grid ``t_k = k dt``, at every ``m``-th sample,
``m = max(1, round(1 / (rate dt)))`` (:func:`period_samples`), starting at k = 0; the USBL fix
of the state at ``t_j`` is delivered ``d = ceil(latency / dt)`` samples later, stamped ``t_j``.
The schedule is therefore a pure function of the rates, which is what lets the estimator (and
the graph's lockstep) know when it has everything of stamp ``t_k``.

Randomness is a pure function of ``(seed, stream, k)`` exactly as the sea conditions'
(:class:`~auv_sync_ros.core.conditions._Normals`): blocks of normals from
``PCG64(SeedSequence([seed, stream, block]))``; Bernoulli events (a DVL dropout, a USBL outlier)
are a normal beyond its quantile, so one generator kind serves all. The gyro bias random walk is
a cumulative sum tabulated a block at a time (:class:`_BiasWalk`), recomputed from block 0 if an
earlier sample is asked for. The stateful pieces are the queues of fixes in flight (USBL, relative):
call :meth:`SensorSuite.sample` once per sample, in order (the plant node does, like ``Sea.step``).

The relative fix is the one reading that needs another vehicle's truth: AUV-S's position relative
to AUV-M's at the fix's instant ``t_j``, computed when it is delivered (``t_j + latency``) from
AUV-S's state kept since ``t_j`` and AUV-M's true state of ``t_j`` (the ``peer`` argument of
:meth:`SensorSuite.sample`; the plant node's is AUV-M's ``odom/ground_truth``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import NamedTuple

import numpy as np

from auv_sync_ros.core.conditions import BLOCK, _BlockSeries, _gauss_markov, _Normals
from auv_sync_ros.core.schema import param, validate

STREAM_SENSORS = 100
"""First stream id of the sensors: ``STREAM_SENSORS + 8 role + i``, i = imu, gyro bias, dvl, depth, usbl,
initial estimate, relative fix, AHRS attitude error."""

_ROLE = {"master": 0, "slave": 1}
_I_IMU, _I_BIAS, _I_DVL, _I_DEPTH, _I_USBL = range(5)
_I_RELATIVE = 6  # 5 is the initial estimate's (initial_estimate)
_I_ATTITUDE = 7
_TWO_PI = 2.0 * math.pi
GRAVITY = 9.80665
"""Standard gravity (m/s^2), for the pressure <-> depth conversion."""


@dataclass(frozen=True)
class ImuParams:
    """AHRS/IMU: attitude (pitch, yaw) and gyro rates (q, r) with white noise and a bias random walk."""

    name: str = field(default="", compare=False)
    enabled: bool = param(False, "publish and fuse the AHRS/IMU", read_only=True)
    rate: float = param(100.0, "output rate (rounded to a whole number of controller samples)", unit="Hz",
                        lo=0.0, lo_open=True, hi=1000.0, read_only=True)  # fmt: skip
    pitch_std: float = param(0.0035, "std of the pitch output's slowly varying error (MTi-630: 0.2 deg RMS "
                             "accuracy)", unit="rad", lo=0.0, hi=1.0, read_only=True)  # fmt: skip
    yaw_std: float = param(0.0175, "std of the yaw output's slowly varying error (MTi-630: 1 deg RMS "
                           "accuracy, magnetic)", unit="rad", lo=0.0, hi=1.0, read_only=True)  # fmt: skip
    attitude_correlation_time: float = param(
        10.0, "correlation time of the pitch and yaw errors (first-order Gauss-Markov: magnetic deviation "
        "and tilt residuals change as the vehicle turns; 0: white)", unit="s", lo=0.0, hi=3600.0,
        read_only=True,
    )  # fmt: skip
    attitude_noise_std: float = param(
        8.7e-4, "white noise std of the pitch and yaw outputs per sample (0.05 deg: Xsens's angular "
        "resolution); the variance the reading carries", unit="rad", lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    gyro_noise_density: float = param(
        1.2e-4, "gyro white-noise density (MTi-630: 0.007 deg/s/sqrt(Hz)); per sample: density sqrt(rate)",
        unit="rad/s/sqrt(Hz)", lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    gyro_bias_std: float = param(5e-4, "std of the turn-on gyro bias of q and r (typical, after calibration)",
                                 unit="rad/s", lo=0.0, hi=1.0, read_only=True)  # fmt: skip
    gyro_bias_walk: float = param(
        2e-5, "gyro bias random walk (typical for an 8 deg/h in-run bias stability)", unit="rad/s/sqrt(s)",
        lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")


@dataclass(frozen=True)
class DvlParams:
    """Doppler velocity log (bottom track): body velocity (u, v, w) with noise, a scale factor, dropouts."""

    name: str = field(default="", compare=False)
    enabled: bool = param(False, "publish and fuse the DVL", read_only=True)
    rate: float = param(5.0, "ping rate (Pathfinder: up to 10 Hz; DVL1000: up to 8 Hz)", unit="Hz", lo=0.0,
                        lo_open=True, hi=1000.0, read_only=True)  # fmt: skip
    velocity_std: tuple[float, float, float] = param(
        (0.003, 0.003, 0.003), "single-ping noise std of u v w (typical at 1 m/s, 1 MHz class)",
        unit="m/s, m/s, m/s", lo=0.0, hi=10.0, read_only=True,
    )  # fmt: skip
    scale_factor: float = param(
        0.001, "constant scale-factor error s: measured = (1 + s) true (DVL1000 long-term: 0.1 %)",
        unit="1", lo=-0.5, hi=0.5, read_only=True,
    )  # fmt: skip
    dropout: float = param(0.02, "probability that a ping has no bottom lock (no measurement)", unit="1",
                           lo=0.0, hi=1.0, hi_open=True, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")


@dataclass(frozen=True)
class DepthParams:
    """Pressure sensor: depth z (NED, positive down) with white noise; pressure = p_atm + rho g z."""

    name: str = field(default="", compare=False)
    enabled: bool = param(False, "publish and fuse the pressure (depth) sensor", read_only=True)
    rate: float = param(10.0, "output rate (Bar30: up to ~50 Hz)", unit="Hz", lo=0.0, lo_open=True, hi=1000.0,
                        read_only=True)  # fmt: skip
    std: float = param(0.01, "depth noise std (Bar30 resolution 0.2 mbar = 2 mm; typical 1 cm in motion)",
                       unit="m", lo=0.0, hi=100.0, read_only=True)  # fmt: skip
    fluid_density: float = param(1025.0, "water density rho of the pressure <-> depth conversion",
                                 unit="kg/m^3", lo=900.0, hi=1100.0, read_only=True)  # fmt: skip
    atmospheric_pressure: float = param(101325.0, "surface pressure p_atm of the conversion", unit="Pa",
                                        lo=5e4, hi=1.5e5, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")


@dataclass(frozen=True)
class UsblParams:
    """USBL-class position fix (x, y, z NED): noise growing with slant range, latency, outliers."""

    name: str = field(default="", compare=False)
    enabled: bool = param(False, "publish and fuse the USBL fix", read_only=True)
    rate: float = param(1.0, "fix rate (interrogation cycle)", unit="Hz", lo=0.0, lo_open=True, hi=100.0,
                        read_only=True)  # fmt: skip
    std: float = param(0.1, "noise std per axis at zero slant range", unit="m", lo=0.0, hi=100.0,
                       read_only=True)  # fmt: skip
    range_std: float = param(
        0.01, "noise std per axis per metre of slant range (Micro-Ranger 2 / S2C class: ~1 % of range)",
        unit="1", lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    latency: float = param(0.5, "delay from the fix's instant to its delivery (rounded up to a sample)",
                           unit="s", lo=0.0, hi=10.0, read_only=True)  # fmt: skip
    outlier: float = param(0.02, "probability that a fix is an outlier (multipath)", unit="1", lo=0.0, hi=1.0,
                           hi_open=True, read_only=True)  # fmt: skip
    outlier_std: float = param(3.0, "std per axis of an outlier's extra error", unit="m", lo=0.0, hi=1000.0,
                               read_only=True)  # fmt: skip
    head: tuple[float, float, float] = param((0.0, 0.0, 0.0), "position of the USBL transceiver (NED)",
                                             unit="m, m, m", lo=-1e5, hi=1e5, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")


@dataclass(frozen=True)
class RelativeParams:
    """Relative fix (AUV-S only): AUV-S's position relative to AUV-M, ``p_S - p_M`` (NED axes), from an
    inverted USBL on AUV-S ranging AUV-M's transponder (or an optical docking sensor): noise growing
    with the range between the vehicles, latency, outliers."""

    name: str = field(default="", compare=False)
    enabled: bool = param(False, "publish and fuse the relative fix to AUV-M (AUV-S only)", read_only=True)
    rate: float = param(1.0, "fix rate (ranging cycle)", unit="Hz", lo=0.0, lo_open=True, hi=100.0,
                        read_only=True)  # fmt: skip
    std: float = param(0.01, "noise std per axis at zero range (S2C-class USBL: 1 cm range accuracy)",
                       unit="m", lo=0.0, hi=100.0, read_only=True)  # fmt: skip
    range_std: float = param(
        0.005, "noise std per axis per metre of range between the vehicles (0.1-0.3 deg bearing: 0.2-0.5 %)",
        unit="1", lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    latency: float = param(0.1, "delay from the fix's instant to its delivery (ranging at a few metres and "
                           "processing; rounded up to a sample)", unit="s", lo=0.0, hi=10.0,
                           read_only=True)  # fmt: skip
    outlier: float = param(0.02, "probability that a fix is an outlier (multipath off the hulls)", unit="1",
                           lo=0.0, hi=1.0, hi_open=True, read_only=True)  # fmt: skip
    outlier_std: float = param(1.0, "std per axis of an outlier's extra error", unit="m", lo=0.0, hi=1000.0,
                               read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, f"{self.name}." if self.name else "")


@dataclass(frozen=True)
class VehicleSensors:
    """The sensors of one vehicle (``sensors.<vehicle>.imu.*``, ``.dvl.*``, ``.depth.*``, ``.usbl.*``,
    ``.relative.*``)."""

    imu: ImuParams = field(default_factory=ImuParams)
    dvl: DvlParams = field(default_factory=DvlParams)
    depth: DepthParams = field(default_factory=DepthParams)
    usbl: UsblParams = field(default_factory=UsblParams)
    relative: RelativeParams = field(default_factory=RelativeParams)

    @property
    def on(self) -> bool:
        return (self.imu.enabled or self.dvl.enabled or self.depth.enabled or self.usbl.enabled
                or self.relative.enabled)  # fmt: skip


def _vehicle_sensors(v: str) -> VehicleSensors:
    p = f"sensors.{v}"
    return VehicleSensors(ImuParams(name=f"{p}.imu"), DvlParams(name=f"{p}.dvl"),
                          DepthParams(name=f"{p}.depth"), UsblParams(name=f"{p}.usbl"),
                          RelativeParams(name=f"{p}.relative"))  # fmt: skip


@dataclass(frozen=True)
class Sensors:
    """The navigation sensors of each vehicle (``sensors.master.*``, ``sensors.slave.*``)."""

    master: VehicleSensors = field(default_factory=lambda: _vehicle_sensors("master"))
    slave: VehicleSensors = field(default_factory=lambda: _vehicle_sensors("slave"))


# -- readings -------------------------------------------------------------------------------------


class ImuReading(NamedTuple):
    """AHRS/IMU output: pitch and yaw (yaw wrapped to (-pi, pi]) and gyro q, r, with variances."""

    pitch: float
    yaw: float
    q: float
    r: float
    var: tuple[float, float, float, float]
    """Variances of pitch, yaw, q, r."""


class DvlReading(NamedTuple):
    """DVL bottom-track body velocity (FRD) with its variances."""

    u: float
    v: float
    w: float
    var: tuple[float, float, float]


class DepthReading(NamedTuple):
    """Depth z (NED, m) with its variance."""

    z: float
    var: float


class UsblReading(NamedTuple):
    """A USBL fix of the position at sample ``k`` (its stamp; delivered later), with variances."""

    k: int
    x: float
    y: float
    z: float
    var: tuple[float, float, float]


class RelativeReading(NamedTuple):
    """A relative fix of sample ``k`` (its stamp; delivered later): AUV-S's position minus AUV-M's
    (NED axes, m), with variances."""

    k: int
    x: float
    y: float
    z: float
    var: tuple[float, float, float]


class Readings(NamedTuple):
    """Everything one vehicle's sensors deliver at one sample (None: nothing from that sensor)."""

    imu: ImuReading | None = None
    dvl: DvlReading | None = None
    depth: DepthReading | None = None
    usbl: UsblReading | None = None
    relative: RelativeReading | None = None


NO_READINGS = Readings()


def period_samples(rate: float, dt: float) -> int:
    """Samples between two outputs of a sensor at ``rate`` (Hz) on the grid ``dt``: ``round(1/(rate dt))``."""
    return max(1, round(1.0 / (rate * dt)))


def delay_samples(latency: float, dt: float) -> int:
    """``ceil(latency / dt)`` (to 1e-9 of a sample): samples from a fix's instant to its delivery."""
    return max(0, math.ceil(latency / dt - 1e-9))


def wrap(a: float) -> float:
    """``a`` wrapped to (-pi, pi] (a kernel: the estimator's update compiles it)."""
    # Python's float % is fmod shifted into [0, 2 pi): the same floats as fmod and the shift below,
    # and numba has %, not math.fmod.
    w = (a + math.pi) % _TWO_PI
    if w <= 0.0:
        w += _TWO_PI
    return w - math.pi


class _BiasWalk(_BlockSeries):
    """Gyro bias of q and r at sample k: ``b[k] = b0 + walk sqrt(dt) sum_{1 <= j <= k} n[j]``,
    ``b0 = bias_std n[0]`` (the turn-on bias)."""

    def __init__(self, p: ImuParams, seed: int, stream: int, dt: float) -> None:
        super().__init__()
        self.normals = _Normals(seed, stream, 2)
        self.b0_std = p.gyro_bias_std
        self.step = p.gyro_bias_walk * math.sqrt(dt)
        self.restart()

    def restart(self) -> None:
        self.last = np.zeros(2)

    def block_array(self, b: int) -> np.ndarray:
        n = self.normals.array(b)
        d = self.step * n
        if b == 0:
            d[0] = self.b0_std * n[0]
        out = self.last + np.cumsum(d, axis=0)
        self.last = out[-1]
        return out


class _AttitudeError(_BlockSeries):
    """The AHRS's slowly varying pitch and yaw errors at sample k: stationary first-order
    Gauss-Markov on the controller grid (:func:`~auv_sync_ros.core.conditions._gauss_markov`), std
    ``pitch_std``, ``yaw_std``, correlation time ``attitude_correlation_time`` (0: white)."""

    def __init__(self, p: ImuParams, seed: int, stream: int, dt: float) -> None:
        super().__init__()
        self.normals = _Normals(seed, stream, 2)
        self.sigma = np.array([p.pitch_std, p.yaw_std])
        self.tc = p.attitude_correlation_time
        self.dt = dt
        self.restart()

    def restart(self) -> None:
        self.e = np.zeros(2)

    def block_array(self, b: int) -> np.ndarray:
        e = _gauss_markov(self.e, self.normals.array(b), self.sigma, self.tc, self.dt, b == 0)
        self.e = e[-1]
        return e


class SensorSuite:
    """The sensors of one vehicle, sample by sample: the one implementation that
    :func:`~auv_sync_ros.core.sim.simulate` and the plant node both call.

    Parameters
    ----------
    sensors : VehicleSensors
    role : {"master", "slave"}
    seed : int
        The scenario's seed (``seed``).
    dt : float
        Controller sample period (s).
    """

    def __init__(self, sensors: VehicleSensors, role: str, seed: int, dt: float) -> None:
        self.p = sensors
        self.dt = dt
        base = STREAM_SENSORS + 8 * _ROLE[role]
        imu, dvl, dep, usbl = sensors.imu, sensors.dvl, sensors.depth, sensors.usbl
        self.m_imu = period_samples(imu.rate, dt) if imu.enabled else 0
        self.m_dvl = period_samples(dvl.rate, dt) if dvl.enabled else 0
        self.m_depth = period_samples(dep.rate, dt) if dep.enabled else 0
        self.m_usbl = period_samples(usbl.rate, dt) if usbl.enabled else 0
        self.d_usbl = delay_samples(usbl.latency, dt)
        rel = sensors.relative
        self.m_rel = period_samples(rel.rate, dt) if rel.enabled else 0
        self.d_rel = delay_samples(rel.latency, dt)
        self._n_rel = _Normals(seed, base + _I_RELATIVE, 7)
        self._rel_out = NormalDist().inv_cdf(1.0 - rel.outlier) if rel.outlier > 0.0 else math.inf
        self._rel_queue: list[tuple[int, tuple[float, float, float]]] = []
        self.relative_missed = 0
        """Relative fixes not delivered: AUV-M's truth of their instant was not there (realtime graph)."""
        self._n_imu = _Normals(seed, base + _I_IMU, 4)
        self._attitude = _AttitudeError(imu, seed, base + _I_ATTITUDE, dt)
        self._bias = _BiasWalk(imu, seed, base + _I_BIAS, dt)
        self._n_dvl = _Normals(seed, base + _I_DVL, 4)
        self._n_depth = _Normals(seed, base + _I_DEPTH, 1)
        self._n_usbl = _Normals(seed, base + _I_USBL, 7)
        gyro = imu.gyro_noise_density * math.sqrt(1.0 / (self.m_imu * dt)) if imu.enabled else 0.0
        self._imu_std = (imu.attitude_noise_std, imu.attitude_noise_std, gyro, gyro)
        # The reading's variances are of its white noise only: the attitude's slowly varying error,
        # like the gyro's bias, is not independent from sample to sample, and a filter that fused it
        # as if it were would count every reading as new information (it models both as states).
        self.imu_var = (imu.attitude_noise_std**2, imu.attitude_noise_std**2, gyro * gyro, gyro * gyro)
        sv = dvl.velocity_std
        self.dvl_var = (sv[0] * sv[0], sv[1] * sv[1], sv[2] * sv[2])
        self._dvl_drop = NormalDist().inv_cdf(1.0 - dvl.dropout) if dvl.dropout > 0.0 else math.inf
        self._usbl_out = NormalDist().inv_cdf(1.0 - usbl.outlier) if usbl.outlier > 0.0 else math.inf
        self._queue: list[UsblReading] = []

    @property
    def on(self) -> bool:
        return self.p.on

    def attitude_error(self, k: int) -> tuple[float, float]:
        """The AHRS's true slowly varying pitch and yaw errors at sample k (rad)."""
        e = self._attitude.at(k)
        return e[0], e[1]

    def gyro_bias(self, k: int) -> tuple[float, float]:
        """The true gyro bias of (q, r) at sample k (rad/s)."""
        b = self._bias.at(k)
        return b[0], b[1]

    def relative_due(self, k: int) -> int | None:
        """The instant (sample) of the relative fix delivered at k, or None: the sample of AUV-M's
        truth that :meth:`sample` at k will ask ``peer`` for (the plant's lockstep waits for it)."""
        q = self._rel_queue
        if q and q[0][0] + self.d_rel <= k:
            return q[0][0]
        if self.m_rel and self.d_rel == 0 and k % self.m_rel == 0:
            return k
        return None

    def sample(self, k: int, x: Sequence[float],
               peer: Callable[[int], Sequence[float] | None] | None = None) -> Readings:  # fmt: skip
        """What the sensors deliver at sample k of the vehicle whose true state at ``t_k`` is ``x``.

        ``peer(j)``: AUV-M's true state at sample j (or None if unknown), for the relative fix of
        instant j delivered at k; without it no relative fix is delivered. Call once per sample, in
        order (the fixes in flight are queued here).
        """
        imu = dvl = depth = usbl = rel = None
        p = self.p
        if self.m_imu and k % self.m_imu == 0:
            n = self._n_imu.row(k)
            s = self._imu_std
            eth, eps = self._attitude.at(k)
            bq, br = self.gyro_bias(k)
            imu = ImuReading(x[3] + eth + s[0] * n[0], wrap(x[4] + eps + s[1] * n[1]),
                             x[8] + bq + s[2] * n[2], x[9] + br + s[3] * n[3], self.imu_var)  # fmt: skip
        if self.m_dvl and k % self.m_dvl == 0:
            n = self._n_dvl.row(k)
            if n[3] <= self._dvl_drop:
                g = 1.0 + p.dvl.scale_factor
                s3 = p.dvl.velocity_std
                dvl = DvlReading(g * x[5] + s3[0] * n[0], g * x[6] + s3[1] * n[1], g * x[7] + s3[2] * n[2],
                                 self.dvl_var)  # fmt: skip
        if self.m_depth and k % self.m_depth == 0:
            depth = DepthReading(x[2] + p.depth.std * self._n_depth.row(k)[0], p.depth.std**2)
        if self.m_usbl:
            if k % self.m_usbl == 0:
                self._queue.append(self._fix(k, x))
            if self._queue and self._queue[0].k + self.d_usbl <= k:
                usbl = self._queue.pop(0)
        if self.m_rel:
            if k % self.m_rel == 0:
                self._rel_queue.append((k, (x[0], x[1], x[2])))
            q = self._rel_queue
            if q and q[0][0] + self.d_rel <= k:
                j, ps = q.pop(0)
                xm = None if peer is None else peer(j)
                if xm is None:
                    self.relative_missed += 1
                else:
                    rel = self._relative(j, ps, xm)
        return Readings(imu, dvl, depth, usbl, rel)

    def _relative(self, j: int, ps: Sequence[float], xm: Sequence[float]) -> RelativeReading:
        r = self.p.relative
        n = self._n_rel.row(j)
        d = (ps[0] - xm[0], ps[1] - xm[1], ps[2] - xm[2])
        s = r.std + r.range_std * math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        o = r.outlier_std if n[6] > self._rel_out else 0.0
        m = (d[0] + s * n[0] + o * n[3], d[1] + s * n[1] + o * n[4], d[2] + s * n[2] + o * n[5])
        # The device reports the std of the range it measured, as the USBL does.
        sm = r.std + r.range_std * math.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2])
        v = sm * sm
        return RelativeReading(j, m[0], m[1], m[2], (v, v, v))

    def _fix(self, k: int, x: Sequence[float]) -> UsblReading:
        u = self.p.usbl
        n = self._n_usbl.row(k)
        hx, hy, hz = u.head
        slant = math.sqrt((x[0] - hx) ** 2 + (x[1] - hy) ** 2 + (x[2] - hz) ** 2)
        s = u.std + u.range_std * slant
        o = u.outlier_std if n[6] > self._usbl_out else 0.0
        px, py, pz = x[0] + s * n[0] + o * n[3], x[1] + s * n[1] + o * n[4], x[2] + s * n[2] + o * n[5]
        # The device reports the std of the range it measured (it does not know the true one).
        sm = u.std + u.range_std * math.sqrt((px - hx) ** 2 + (py - hy) ** 2 + (pz - hz) ** 2)
        v = sm * sm
        return UsblReading(k, px, py, pz, (v, v, v))


def initial_estimate(
    x0: Sequence[float], p0_diag: Sequence[float], role: str, seed: int
) -> tuple[float, ...]:
    """The estimator's initial state of a vehicle that truly starts at ``x0``: ``x0 + sqrt(P0) n``
    (the first 10 of ``p0_diag``), n from stream ``STREAM_SENSORS + 8 role + 5`` of ``seed``.

    The initial navigation error is drawn from the filter's own initial covariance, so the filter
    is consistent from the start (an exact start would make its NEES too small for a while)."""
    n = _Normals(seed, STREAM_SENSORS + 8 * _ROLE[role] + 5, 10).row(0)
    return tuple(x + math.sqrt(v) * e for x, v, e in zip(x0, p0_diag[:10], n, strict=True))


def make_sensors(sensors: VehicleSensors, role: str, seed: int, dt: float) -> SensorSuite | None:
    """The :class:`SensorSuite` of ``sensors``, or None when every sensor of the vehicle is off."""
    return SensorSuite(sensors, role, seed, dt) if sensors.on else None


__all__ = [
    "BLOCK",
    "NO_READINGS",
    "DepthParams",
    "DepthReading",
    "DvlParams",
    "DvlReading",
    "ImuParams",
    "ImuReading",
    "Readings",
    "RelativeParams",
    "RelativeReading",
    "SensorSuite",
    "Sensors",
    "UsblParams",
    "UsblReading",
    "VehicleSensors",
    "delay_samples",
    "initial_estimate",
    "make_sensors",
    "period_samples",
    "wrap",
]  # fmt: skip
