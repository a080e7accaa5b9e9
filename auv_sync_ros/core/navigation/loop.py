"""The navigation chain of an offline mission: both vehicles' sensors -> their estimators.

:func:`~auv_sync_ros.core.sim.simulate` calls :meth:`NavigationLoop.feed` at every sample with
the true states; the estimates it returns are what the controller (and, over the acoustic link,
AUV-S of AUV-M) is given. It also keeps what the consistency checks need: each vehicle's NEES of
the 10-state and the estimate's standard deviations.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from auv_sync_ros.core.navigation import nees
from auv_sync_ros.core.navigation.estimator import Estimate, Estimator, make_estimator
from auv_sync_ros.core.navigation.sensors import SensorSuite, initial_estimate

if TYPE_CHECKING:
    from auv_sync_ros.core.scenario import Scenario

State = tuple[float, ...]


class NavigationLoop:
    """Both vehicles' :class:`~.sensors.SensorSuite` and :class:`~.estimator.Estimator` over a mission.

    The estimators run on the controller's model of each vehicle (``Scenario.controller_model()``:
    mismatch applied), start from the scenario's initial states and are fed each vehicle's own
    command over the previous sample (AUV-M: its fixed input; AUV-S: its controller's wrench).
    Each starts from the true initial state plus an error drawn from its initial covariance
    (:func:`~.sensors.initial_estimate`). With AUV-S's relative fix on, AUV-S's sensors are given
    AUV-M's true states and its filter AUV-M's estimates (:meth:`~.estimator.Estimator.reference`).
    """

    def __init__(self, scenario: Scenario) -> None:
        model = scenario.controller_model()
        sc, nav, dt = scenario, scenario.navigation, scenario.dt
        self.suites = (SensorSuite(sc.sensors.master, "master", sc.seed, dt),
                       SensorSuite(sc.sensors.slave, "slave", sc.seed, dt))  # fmt: skip
        x0m = initial_estimate(sc.x0_master, nav.master.initial_estimate_covariance, "master", sc.seed)
        x0s = initial_estimate(sc.x0_slave, nav.slave.initial_estimate_covariance, "slave", sc.seed)
        self.estimators: tuple[Estimator, Estimator] = (
            make_estimator(nav.master, sc.sensors.master, model.master, dt, x0m),
            make_estimator(nav.slave, sc.sensors.slave, model.slave, dt, x0s),
        )
        self.rows = array("d")
        self._truth_m: dict[int, Sequence[float]] = {}
        self.relative = self.suites[1].m_rel > 0
        self._em: Estimate | None = None

    def feed(
        self, k: int, xm: Sequence[float], xs: Sequence[float], um: Sequence[float], us: Sequence[float]
    ) -> tuple[State, State]:
        """The estimates of AUV-M and AUV-S at sample k from their true states at ``t_k``; ``um``,
        ``us``: their commands over ``[t_k-1, t_k)``."""
        return self.master(k, xm, um), self.slave(k, xs, us)

    def master(self, k: int, xm: Sequence[float], um: Sequence[float]) -> State:
        """AUV-M's estimate at sample k (call before :meth:`slave` of the same k)."""
        suite, est = self.suites[0], self.estimators[0]
        if self.relative:  # AUV-S's relative fixes need AUV-M's truth of their instant
            self._truth_m[k] = xm
            self._truth_m.pop(k - self.suites[1].d_rel - 1, None)
        e = est.step(k, suite.sample(k, xm, None), um)
        self._em = e
        self._row(xm, e)
        return e.x

    def slave(self, k: int, xs: Sequence[float], us: Sequence[float], frame: Sequence[float] | None = None
              ) -> State:  # fmt: skip
        """AUV-S's estimate at sample k. With the relative fix its filter is given AUV-M's estimate of
        k as its frame, or ``frame``: AUV-M as the acoustic link gives it to AUV-S (the state the
        controller is given too), with the covariance of AUV-M's estimate of k (the link carries no
        covariance: what its prediction adds is not in it)."""
        if self.relative:
            e = self._em
            if e is None:
                raise RuntimeError("NavigationLoop.slave() before master() of the first sample")
            self.estimators[1].reference(k, e.x if frame is None else frame, e.cov[:3, :3], e.cov[4, 4])
        e = self.estimators[1].step(k, self.suites[1].sample(k, xs, self._truth_m.get), us)
        self._row(xs, e)
        return e.x

    def _row(self, x: Sequence[float], e: Estimate) -> None:
        self.rows.append(nees(x, e))
        self.rows.extend(np.sqrt(np.diag(e.cov)[:10]).tolist())

    def columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``nees_m``, ``nav_std_m``, ``nees_s``, ``nav_std_s`` of the samples fed: (n,), (n, 10), ..."""
        m = np.frombuffer(self.rows, dtype=float).reshape(-1, 22)
        return m[:, 0].copy(), m[:, 1:11].copy(), m[:, 11].copy(), m[:, 12:22].copy()


def chi2_band(dof: int, level: float = 0.95) -> tuple[float, float]:
    """The two-sided ``level`` band of the chi-square law with ``dof`` degrees of freedom (Wilson-Hilferty,
    within 1 % of the exact quantiles for dof >= 10; scipy is not a core dependency)."""
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.5 + level / 2.0)
    c = 2.0 / (9.0 * dof)

    def q(zz: float) -> float:
        return float(dof * (1.0 - c + zz * math.sqrt(c)) ** 3)

    return q(-z), q(z)
