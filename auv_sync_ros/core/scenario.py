"""The simulation scenario: both vehicles, initial states, timing, gains. Defaults are the paper's.

Every default is traceable to Chai et al. (2025): vehicle parameters to Tables 1 (AUV-S) and 2
(AUV-M), everything else to Section 4. ``config/paper_scenario.yaml`` states the same values with
units; a test asserts that the file and these defaults agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from auv_sync_ros.core.controllers import (
    Adp,
    AdpParams,
    Controller,
    OsmAdp,
    OsmAdpParams,
    Plants,
)
from auv_sync_ros.core.vehicle import THETA_LIMIT, State, Vec5, VehicleParams, _scalar, _vec5
from auv_sync_ros.errors import ConfigError

PAPER_SLAVE = VehicleParams(
    name="slave",
    mass=185.0,
    inertia=(215.0, 265.0, 265.0, 80.0, 80.0),
    linear_damping=(70.0, 100.0, 100.0, 50.0, 50.0),
    quadratic_damping=(100.0, 200.0, 200.0, 100.0, 100.0),
    weight=1813.0,
    buoyancy=1813.0,
    bg=0.02,
)
"""AUV-S, paper Table 1."""

PAPER_MASTER = VehicleParams(
    name="master",
    mass=30.5,
    inertia=(31.43, 66.0, 66.0, 8.33, 8.33),
    linear_damping=(1.35, 66.6, 66.6, 6.87, 6.87),
    quadratic_damping=(1.62, 131.0, 131.0, 9.4, 9.4),
    weight=299.0,
    buoyancy=299.0,
    bg=0.01987,
)
"""AUV-M, paper Table 2."""


@dataclass(frozen=True)
class Scenario:
    """A master-slave recovery scenario (paper Section 4 by default).

    Parameters
    ----------
    master, slave : VehicleParams
        AUV-M (Table 2) and AUV-S (Table 1).
    master_input : 5 floats
        Fixed body input of AUV-M, ``tau_v,M = [1, 1, 1, 1, 1]`` (N, N·m).
    eta0_master, nu0_master, eta0_slave, nu0_slave : 5 floats
        Initial poses (m, rad) and body velocities (m/s, rad/s).
    duration : float
        Mission length (s), 200 in the paper.
    dt : float
        Controller sample period and zero-order-hold interval (s), 0.01 in the paper.
    plant_substeps : int
        RK4 steps of each plant per controller sample (plant step ``dt / plant_substeps``).
    wrench_limit : 5 floats
        Clip of the slave's body wrench ``[X, Y, Z, M, N]`` (N, N·m), the actuator limit the
        command is published with; far above what the paper's scenario needs.
    osm_adp, adp : OsmAdpParams, AdpParams
        Controller gains.
    """

    master: VehicleParams = PAPER_MASTER
    slave: VehicleParams = PAPER_SLAVE
    master_input: Vec5 = (1.0, 1.0, 1.0, 1.0, 1.0)
    eta0_master: Vec5 = (2.0, 2.0, 2.0, 0.0, 0.0)
    nu0_master: Vec5 = (0.0, 0.0, 0.0, 0.0, 0.0)
    eta0_slave: Vec5 = (0.0, 0.0, 0.0, 0.0, 0.0)
    nu0_slave: Vec5 = (0.0, 0.0, 0.0, 0.0, 0.0)
    duration: float = 200.0
    dt: float = 0.01
    plant_substeps: int = 1
    wrench_limit: Vec5 = (5000.0, 5000.0, 5000.0, 1000.0, 1000.0)
    osm_adp: OsmAdpParams = field(default_factory=OsmAdpParams)
    adp: AdpParams = field(default_factory=AdpParams)

    def __post_init__(self) -> None:
        for name in ("master_input", "eta0_master", "nu0_master", "eta0_slave", "nu0_slave"):
            object.__setattr__(self, name, _vec5(name, getattr(self, name)))
        object.__setattr__(self, "wrench_limit", _vec5("wrench_limit", self.wrench_limit, positive=True))
        object.__setattr__(self, "duration", _scalar("duration", self.duration, positive=True))
        object.__setattr__(self, "dt", _scalar("dt", self.dt, positive=True))
        if self.dt > 0.1:
            raise ConfigError(
                "dt", f"must be <= 0.1 s (the sampled loop is unstable far sooner), got {self.dt}"
            )
        if isinstance(self.plant_substeps, bool) or not isinstance(self.plant_substeps, int):
            raise ConfigError("plant_substeps", "must be an integer")
        if not 1 <= self.plant_substeps <= 1000:
            raise ConfigError("plant_substeps", f"must be in [1, 1000], got {self.plant_substeps}")
        n = self.duration / self.dt
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ConfigError("duration", f"must be a whole number of dt ({self.dt} s), got {self.duration}")
        for name in ("eta0_master", "eta0_slave"):
            theta = getattr(self, name)[3]
            if abs(theta) >= THETA_LIMIT:
                raise ConfigError(f"{name}[3]", f"|theta| must be < {math.degrees(THETA_LIMIT):.0f} deg")

    @property
    def steps(self) -> int:
        """Number of controller samples after t = 0 (``duration / dt``)."""
        return round(self.duration / self.dt)

    @property
    def x0_master(self) -> State:
        return tuple(self.eta0_master) + tuple(self.nu0_master)

    @property
    def x0_slave(self) -> State:
        return tuple(self.eta0_slave) + tuple(self.nu0_slave)

    @property
    def plants(self) -> Plants:
        return Plants(self.master, self.slave, self.master_input, self.wrench_limit)


def make_controller(name: str, scenario: Scenario) -> Controller:
    """The controller called ``name`` (``osm_adp`` or ``adp``) for ``scenario``."""
    if name == "osm_adp":
        return OsmAdp(scenario.osm_adp, scenario.plants, scenario.dt)
    if name == "adp":
        return Adp(scenario.adp, scenario.plants, scenario.dt, scenario.osm_adp)
    raise ConfigError("controller", f"must be 'osm_adp' or 'adp', got {name!r}")
