"""What AUV-S knows about AUV-M: the acoustic link that carries AUV-M's state, and the estimate
of AUV-M's acceleration from the states it delivers (``master_knowledge: measured``).

One object, :class:`MasterChannel`, turns the master's measured state at each controller sample
into the master state the controller is given and, under ``measured``, the acceleration estimate
it passes as ``master_accel`` to :meth:`~auv_sync_ros.core.controllers.Controller.step`. The
offline ``simulate()`` and the ROS ``link`` node call the same :meth:`MasterChannel.step`.

Link model (all in controller samples k, t_k = k dt; ``docs/master-knowledge.md``)::

    transmission j at k_j = ceil(j / (rate dt))      the measured state x_M(t_{k_j}) is sent
    lost_j = u_j < loss,  u_j ~ U[0, 1)             the j-th draw of PCG64(SeedSequence([seed, stream]))
    delivered at k_j + L,  L = ceil(latency / dt)    latency quantised up to the next controller sample

Between deliveries the controller is given the last delivered state ``x_r`` (stamped k_r), aged
``a = (k - k_r) dt``: ``hold`` gives it as is; ``predict`` extrapolates it in the earth frame with
constant acceleration, ``eta = eta_r + eta_dot_r a + A a^2 / 2``, ``eta_dot = eta_dot_r + A a``
(``A``: the estimate below, made under either knowledge), and returns ``nu = R(eta)^-1 eta_dot``.
The acceleration is applied for at most twice the age an on-time update reaches (one lost packet),
``a_max = 2 (1/rate + L dt)``; an older state (more packets lost) is carried on at the velocity it
had reached by then::

    b = min(a, a_max):  eta = eta_r + eta_dot_r a + A (b a - b^2 / 2),  eta_dot = eta_dot_r + A b

Why: without the cap a few lost packets in a row let the quadratic term of a noisy estimate run
away (the harsh scenario lost AUV-S at t = 113 s, pitched to the model's limit); capping at one
on-time age cost the acoustic scenario a 4x larger peak force; twice that age keeps both
(docs/master-knowledge.md, "Hold or predict"). With no loss the cap never acts.

Acceleration estimate from the delivered states only (no AUV-M model, no AUV-M input): the finite
difference of the earth-frame velocities of successive delivered samples, low-passed by a
first-order lag of time constant ``T`` discretised exactly for the (irregular) interval ``h``::

    A_raw = (eta_dot_j - eta_dot_{j-1}) / h,   A <- A + (1 - exp(-h / T)) (A_raw - A)

The mission starts from a known fix: AUV-S is given AUV-M's state at the first sample (the
mission plan's rendezvous point), counted neither as received nor as lost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.vehicle import Vec5, body_to_earth, earth_to_body
from auv_sync_ros.errors import ConfigError

KNOWLEDGE = ("model", "measured")
"""``master_knowledge``: ``model`` (the paper: AUV-M's model and body input known exactly) or
``measured`` (only AUV-M's delivered states; its acceleration estimated by :class:`MasterChannel`)."""

BETWEEN = ("hold", "predict")

_EPS = 1e-9  # ceil() of a ratio that is a whole number up to rounding must not add a sample


@dataclass(frozen=True)
class LinkParams:
    """The acoustic link that carries AUV-M's state to AUV-S (off by default: the paper's perfect link).

    Levels of a short-range acoustic modem / USBL fix (``docs/master-knowledge.md``): 0.5-10 Hz,
    0.1-1 s latency, 0-30 % loss. Across fields (checked with the controller's ``dt``, see
    :meth:`check_rate`): the rate is at most the controller's ``1 / dt``.
    """

    enabled: bool = param(False, "carry AUV-M's state over the link model (off: every sample, no delay)",
                          read_only=True)  # fmt: skip
    rate: float = param(2.0, "update rate of AUV-M's state over the link (at most the controller rate 1/dt)",
                        unit="Hz", lo=0.0, lo_open=True, hi=1000.0, read_only=True)  # fmt: skip
    latency: float = param(0.3, "delay from AUV-M's measurement to its delivery (rounded up to a sample)",
                           unit="s", lo=0.0, hi=60.0, read_only=True)  # fmt: skip
    loss: float = param(0.1, "probability that a transmission is lost", unit="1", lo=0.0, hi=1.0,
                        hi_open=True, read_only=True)  # fmt: skip
    seed: int = param(0, "seed of the loss draws (SeedSequence([seed, stream]))", unit="1", lo=0,
                      hi=2**31 - 1, read_only=True)  # fmt: skip
    stream: int = param(0, "stream of the loss draws, for independent links under one seed", unit="1",
                        lo=0, hi=2**31 - 1, read_only=True)  # fmt: skip
    between: str = param("predict", "between updates: hold the last state, or predict it (constant "
                         "earth-frame acceleration by its age)", choices=BETWEEN, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "link.")

    def check_rate(self, dt: float) -> None:
        """ConfigError naming ``link.rate`` if the link is faster than the controller (``1 / dt``)."""
        if self.rate * dt > 1.0 + _EPS:
            raise ConfigError(
                "link.rate", f"must be <= the controller rate 1/dt = {1.0 / dt:g} Hz, got {self.rate:g}"
            )


@dataclass(frozen=True)
class MasterEstimatorParams:
    """The estimate of AUV-M's earth-frame acceleration under ``master_knowledge: measured``."""

    tau: float = param(0.2, "time constant of the first-order low-pass on the finite-difference "
                       "acceleration (0: none)", unit="s", lo=0.0, hi=100.0, read_only=True)  # fmt: skip

    def __post_init__(self) -> None:
        validate(self, "master_estimator.")


class ChannelConfig(Protocol):
    """What a :class:`MasterChannel` is built from (a ``ControllerConfig`` is one)."""

    @property
    def link(self) -> LinkParams: ...
    @property
    def master_estimator(self) -> MasterEstimatorParams: ...
    @property
    def master_knowledge(self) -> str: ...
    @property
    def dt(self) -> float: ...


def needs_channel(config: ChannelConfig) -> bool:
    """Whether the controller is given anything but AUV-M's measured state and model (the paper's case)."""
    return config.link.enabled or config.master_knowledge == "measured"


class ChannelOutput(NamedTuple):
    """What the controller is given at one sample.

    Attributes
    ----------
    x : 10 floats
        AUV-M's state as the controller sees it (held or predicted), ``(eta, nu)``.
    accel : 5 floats or None
        Estimate of AUV-M's earth-frame acceleration (m/s², rad/s²) under ``measured``, else None.
    fresh : bool
        A state was delivered at this sample.
    age : float
        ``t_k`` minus the stamp of the last delivered state (s).
    """

    x: tuple[float, ...]
    accel: Vec5 | None
    fresh: bool
    age: float


@dataclass
class MasterChannel:
    """The link model, the hold/predict rule and the acceleration estimator (module docstring).

    Call :meth:`step` once per controller sample, with increasing sample indices (a gap, e.g. a
    sample lost in the ROS graph, is allowed: a transmission due in it goes out at the next one).
    The work of a sample is :func:`channel_step`, a kernel on this object's arrays: the link node
    and ``simulate()`` call it here, the compiled mission (``core/fast.py``) calls it compiled.
    """

    link: LinkParams
    estimator: MasterEstimatorParams
    measured: bool
    dt: float

    def __post_init__(self) -> None:
        self.link.check_rate(self.dt)
        on = self.link.enabled
        period = 1.0 / (self.link.rate * self.dt) if on else 1.0
        latency = math.ceil(self.link.latency / self.dt - _EPS) if on else 0
        predict = on and self.link.between == "predict"
        horizon = 2 * (math.ceil(period - _EPS) + latency) * self.dt
        self.params = (period, float(latency), self.link.loss if on else 0.0, 1.0 if predict else 0.0,
                       horizon, float(self.estimator.tau), float(self.dt))  # fmt: skip
        """``(period, latency, loss, predict, horizon, T, dt)`` of :func:`channel_step` (samples, s)."""
        self.capacity = latency + 2  # in flight: at most one sent per sample, each for L samples
        self.reset()

    @classmethod
    def for_config(cls, config: ChannelConfig) -> MasterChannel:
        return cls(config.link, config.master_estimator, config.master_knowledge == "measured", config.dt)

    def reset(self) -> None:
        """Back to the start of a mission (no state received, the loss draws from their start)."""
        self.ints, self.floats, self.ring_k, self.ring_x = channel_state(self.capacity)
        self._draws = loss_draws(self.link, 0)
        self._u = self._draws.tolist()

    @property
    def received(self) -> int:
        """States delivered so far."""
        return int(self.ints[_RECEIVED])

    @property
    def lost(self) -> int:
        """Transmissions lost so far."""
        return int(self.ints[_LOST])

    def step(self, k: int, x_meas: Sequence[float]) -> ChannelOutput:
        """The master state (and acceleration estimate) the controller is given at sample ``k``.

        Parameters
        ----------
        k : int
            Controller sample index (t_k = k dt).
        x_meas : 10 floats
            AUV-M's measured state at t_k, ``(eta, nu)``.
        """
        ev = int(self.ints[_EVENTS])
        if ev >= len(self._u):  # the next block of loss draws (the same stream as one draw each)
            self._draws = loss_draws(self.link, len(self._u) + _DRAW_BLOCK)
            self._u = self._draws.tolist()
        out, fresh, age, acc = channel_step(
            k, tuple(x_meas), self.ints, self.floats, self.ring_k, self.ring_x, self._u[ev], self.params
        )
        return ChannelOutput(out, acc if self.measured else None, fresh, age)


_DRAW_BLOCK = 1024
# Indices of MasterChannel.ints (the channel's integer state).
_NEXT_J, _K_LAST, _HEAD, _COUNT, _RECEIVED, _LOST, _EVENTS = range(7)


def loss_draws(link: LinkParams, n: int) -> np.ndarray:
    """The first ``max(n, 1024)`` uniform draws of the link's loss stream (``PCG64(SeedSequence([seed,
    stream]))``): the j-th decides the j-th transmission (``random(n)`` is the stream of ``n`` scalar
    draws)."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([link.seed, link.stream])))
    return rng.random(max(n, _DRAW_BLOCK))


def channel_state(capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A channel at the start of a mission: ``ints`` (next transmission j, k of the last delivered
    state, ring head, ring count, received, lost, transmissions drawn), ``floats`` (the last delivered
    state (10), its earth velocity (5), the acceleration estimate (5)), the ring of states in flight
    (send sample, state), ``capacity`` deep."""
    ints = np.zeros(7, dtype=np.int64)
    ints[_K_LAST] = -1
    return ints, np.zeros(20), np.zeros(capacity, dtype=np.int64), np.zeros((capacity, 10))


def channel_step(
    k: int, x: Any, ints: Any, floats: Any, ring_k: Any, ring_x: Any, u: float, par: tuple[float, ...]
) -> tuple[tuple[float, ...], bool, float, tuple[float, float, float, float, float]]:
    """One sample of :class:`MasterChannel` (the module docstring's model) on its arrays, updated in place.

    ``u`` is the loss draw of the next transmission (used only if one is due at ``k``); ``par`` is
    :attr:`MasterChannel.params`. Returns the state given (10), whether one was delivered, its age
    (s) and the acceleration estimate (5).
    """
    period, latency, loss, predict, horizon, T, dt = par
    if ints[1] < 0:  # the known initial fix
        _deliver(k, x, ints, floats, T, dt)
    if k >= math.ceil(ints[0] * period - _EPS):
        # Every transmission due by k goes out now (one, unless samples were skipped).
        while k >= math.ceil(ints[0] * period - _EPS):
            ints[0] += 1
        ints[6] += 1
        if u < loss:
            ints[5] += 1
        else:
            cap = len(ring_k)
            i = (ints[2] + ints[3]) % cap
            ring_k[i] = k
            for c in range(10):
                ring_x[i, c] = x[c]
            ints[3] += 1
    fresh = False
    lat = int(latency)
    while ints[3] > 0 and ring_k[ints[2]] + lat <= k:
        h = ints[2]
        xs = (ring_x[h, 0], ring_x[h, 1], ring_x[h, 2], ring_x[h, 3], ring_x[h, 4], ring_x[h, 5],
              ring_x[h, 6], ring_x[h, 7], ring_x[h, 8], ring_x[h, 9])  # fmt: skip
        ints[2] = (h + 1) % len(ring_k)
        ints[3] -= 1
        ints[4] += 1
        _deliver(ring_k[h], xs, ints, floats, T, dt)
        fresh = True
    age_k = k - ints[1]
    age = age_k * dt
    f = floats
    out: tuple[float, ...] = (f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9])
    acc = (f[15], f[16], f[17], f[18], f[19])
    if predict > 0.0 and age_k > 0:
        out = _extrapolate(out, (f[10], f[11], f[12], f[13], f[14]), acc, age, horizon)
    return out, fresh, age, acc


def _deliver(ks: int, x: Any, ints: Any, floats: Any, T: float, dt: float) -> None:
    """Take the delivered state of sample ``ks`` as the latest; update the estimate from it."""
    v = body_to_earth(x)
    if ints[1] >= 0 and ks > ints[1]:
        h = (ks - ints[1]) * dt
        g = 1.0 - math.exp(-h / T) if T > 0.0 else 1.0
        for i in range(5):
            a = floats[15 + i]
            floats[15 + i] = a + g * ((v[5 + i] - floats[10 + i]) / h - a)
    elif ints[1] >= 0:
        return  # a copy of a sample already held (the initial fix sent again)
    ints[1] = ks
    for i in range(10):
        floats[i] = x[i]
    for i in range(5):
        floats[10 + i] = v[5 + i]


def _extrapolate(
    x: Sequence[float], v: Sequence[float], acc: Sequence[float], age: float, horizon: float
) -> tuple[float, ...]:
    """``x`` (with earth velocity ``v``) moved ``age`` seconds on, accelerating for at most ``horizon`` s."""
    if age <= horizon:
        b, h2 = age, 0.5 * age * age
    else:
        b, h2 = horizon, horizon * age - 0.5 * horizon * horizon
    # Written out: this runs at every sample of a link mission (simulate_fast's Python part).
    return earth_to_body((
        x[0] + v[0] * age + acc[0] * h2, x[1] + v[1] * age + acc[1] * h2, x[2] + v[2] * age + acc[2] * h2,
        x[3] + v[3] * age + acc[3] * h2, x[4] + v[4] * age + acc[4] * h2,
        v[0] + acc[0] * b, v[1] + acc[1] * b, v[2] + acc[2] * b, v[3] + acc[3] * b, v[4] + acc[4] * b,
    ))  # fmt: skip
