"""Navigation: the vehicles' sensors (:mod:`.sensors`) and each vehicle's filter (:mod:`.estimator`).

Off by default (``navigation.mode: odometry``). With ``navigation.mode: estimator`` the controller
is fed each vehicle's EKF estimate of its sensors instead of the plants' odometry
(``docs/navigation.md``); :func:`check_navigation` is the scenario's rule across the groups.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from auv_sync_ros.core.navigation.estimator import (
    Estimate,
    EstimatorParams,
    Navigation,
    check_estimator,
    kernels,
    make_estimator,
)
from auv_sync_ros.core.navigation.sensors import Sensors, VehicleSensors, make_sensors
from auv_sync_ros.errors import ConfigError

ROLES = ("master", "slave")


def check_navigation(nav: Navigation, sensors: Sensors, noisy: dict[str, bool], dt: float) -> None:
    """ConfigError unless the navigation groups of a scenario fit together.

    The relative fix is AUV-S's (``sensors.master.relative`` cannot be enabled). With
    ``navigation.mode: estimator``: each vehicle has a sensor enabled, its filter's
    ``frequency`` is ``1/dt`` and its ``history_length`` covers the fixes' latencies, and the
    odometry noise (``noise.<vehicle>.*``, the odometry mode's model) is off; sensors enabled in
    ``odometry`` mode would be published but fed to nothing, which is allowed (a graph may run a
    foreign filter on them).
    """
    if sensors.master.relative.enabled:
        raise ConfigError("sensors.master.relative.enabled", "the relative fix is AUV-S's (of itself "
                          "against AUV-M): enable sensors.slave.relative")  # fmt: skip
    if not nav.on:
        return
    for role in ROLES:
        if noisy[role]:
            raise ConfigError(f"noise.{role}", "must be off with navigation.mode: estimator (the controller "
                              "is fed the estimator; model the sensors in sensors.*)")  # fmt: skip
        vs: VehicleSensors = getattr(sensors, role)
        est: EstimatorParams = getattr(nav, role)
        check_estimator(est, vs, dt)


def nees(x_true: Sequence[float], est: Estimate) -> float:
    """Normalised estimation error squared of the 10-state: ``e^T P^-1 e``, ``e = x_hat - x`` (psi
    difference wrapped), ``P`` the estimate's 10 x 10 block (chi-square with 10 dof if consistent).

    A numerically singular ``P`` (a filter with zero process noise on states it has come to know
    exactly) gives the least-squares ``e^T P^+ e`` instead of an exception: the mission is not
    lost for a statistic."""
    e = np.subtract(est.x, x_true)
    e[4] = math.remainder(e[4], 2.0 * math.pi)
    d2 = kernels().nees(e, est.cov)  # a compiled Cholesky solve: 1/10 of np.linalg.solve's call
    if d2 >= 0.0:
        return float(d2)
    return float(e @ np.linalg.lstsq(est.cov[:10, :10], e, rcond=None)[0])


__all__ = ["Estimate", "EstimatorParams", "Navigation", "Sensors", "VehicleSensors", "check_navigation",
           "make_estimator", "make_sensors", "nees"]  # fmt: skip
