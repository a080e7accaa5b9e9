"""The simulation scenario: both vehicles, initial states, timing, gains. Defaults are the paper's.

Every default is traceable to Chai et al. (2025): vehicle parameters to Tables 1 (AUV-S) and 2
(AUV-M), everything else to Section 4. ``config/paper_scenario.yaml`` states the same values with
units; a test asserts that the file and these defaults agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from auv_sync_ros.core.actuation.thrusters import Thrusters
from auv_sync_ros.core.baselines import Pid, PidParams, Smc, SmcParams, check_sampling
from auv_sync_ros.core.conditions import (
    Current,
    Mismatch,
    PlantConditions,
    SensorNoise,
    ThrusterLag,
    Waves,
)
from auv_sync_ros.core.controllers import (
    CONTROLLERS,
    Adp,
    AdpParams,
    Controller,
    OsmAdp,
    OsmAdpParams,
    OsmAdpSampled,
    Plants,
)
from auv_sync_ros.core.link import KNOWLEDGE, LinkParams, MasterEstimatorParams
from auv_sync_ros.core.navigation import Navigation, Sensors, check_navigation
from auv_sync_ros.core.robust import ROBUST_CONTROLLERS, RobustParams, make_robust
from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.core.standoff import DockingParams, Standoff, StandoffParams, offset_problem
from auv_sync_ros.core.vehicle import THETA_LIMIT, State, Vec5, VehicleParams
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


_POSE = "m, m, m, rad, rad"
_TWIST = "m/s, m/s, m/s, rad/s, rad/s"
_WRENCH = "N, N, N, N m, N m"


@dataclass(frozen=True)
class ControllerConfig:
    """What a controller is built from: both plant models, the master's input, the wrench limit,
    the sample period and the gains. Defaults are the paper's (Tables 1-2, Section 4).

    It is the part of a :class:`Scenario` that a controller sees, so the controller node builds
    exactly this from its ROS parameters: no initial states or mission length it has no use for.
    Parameters are declared on the fields (``docs/parameters.md``).
    """

    master: VehicleParams = PAPER_MASTER
    slave: VehicleParams = PAPER_SLAVE
    master_input: Vec5 = param(
        (1.0,) * 5, "fixed body input of AUV-M, tau_v,M (the controllers' model assumes it too)",
        unit=_WRENCH, key="master.input", read_only=True,
    )  # fmt: skip
    dt: float = param(
        0.01, "controller sample period and zero-order-hold interval", unit="s",
        lo=0.0, lo_open=True, hi=0.1, read_only=True,
    )  # fmt: skip
    wrench_limit: Vec5 = param(
        (5000.0, 5000.0, 5000.0, 1000.0, 1000.0),
        "clip of the slave's body wrench X Y Z M N (actuator limit; never reached in the paper's scenario)",
        unit=_WRENCH, lo=0.0, lo_open=True, read_only=True,
    )  # fmt: skip
    osm_adp: OsmAdpParams = field(default_factory=OsmAdpParams)
    adp: AdpParams = field(default_factory=AdpParams)
    pid: PidParams = field(default_factory=PidParams)
    smc: SmcParams = field(default_factory=SmcParams)
    robust: RobustParams = field(default_factory=RobustParams)
    master_knowledge: str = param(
        "model", "what AUV-S knows of AUV-M: model (its model and input, the paper) or measured (only "
        "its states over the link; acceleration estimated)", choices=KNOWLEDGE, read_only=True,
    )  # fmt: skip
    link: LinkParams = field(default_factory=LinkParams)
    master_estimator: MasterEstimatorParams = field(default_factory=MasterEstimatorParams)
    # The standoff (core/standoff.py, docs/operations.md): zero is the paper's synchronization.
    offset: tuple[float, float, float, float] = param(
        (0.0, 0.0, 0.0, 0.0), "desired pose of AUV-S relative to AUV-M: x ahead, y starboard, z down in "
        "AUV-M's heading frame, and relative heading; 0 = the paper's co-located synchronization",
        unit="m, m, m, rad", lo=-1e3, hi=1e3,
    )  # fmt: skip
    standoff: StandoffParams = field(default_factory=StandoffParams)

    def __post_init__(self) -> None:
        validate(self)
        check_sampling(self.pid, self.smc, self.dt)
        self.link.check_rate(self.dt)
        problem = offset_problem(self.offset, self.standoff.min_distance)
        if problem:
            raise ConfigError("offset", problem)

    def make_standoff(self) -> Standoff | None:
        """The shaped standoff of a mission (None: offset zero and no docking, the paper's)."""
        sd = Standoff(self.offset, self.standoff, self.dt)
        return sd if sd.engaged else None

    @property
    def plants(self) -> Plants:
        return Plants(self.master, self.slave, self.master_input, self.wrench_limit)


@dataclass(frozen=True)
class Scenario(ControllerConfig):
    """A master-slave recovery scenario (paper Section 4 by default): a :class:`ControllerConfig`
    plus the initial states, the mission length and the plants' integration substeps.

    Across fields: ``duration`` is a whole number of ``dt``; ``|theta0| < THETA_LIMIT``.
    The vehicles' initial states are filed under their vehicle (``master.eta0``, ``slave.nu0``).
    """

    eta0_master: Vec5 = param((2.0, 2.0, 2.0, 0.0, 0.0), "initial pose of AUV-M (NED)", unit=_POSE,
                              key="master.eta0", read_only=True)  # fmt: skip
    nu0_master: Vec5 = param((0.0,) * 5, "initial body velocity of AUV-M (FRD)", unit=_TWIST,
                             key="master.nu0", read_only=True)  # fmt: skip
    eta0_slave: Vec5 = param((0.0,) * 5, "initial pose of AUV-S (NED)", unit=_POSE,
                             key="slave.eta0", read_only=True)  # fmt: skip
    nu0_slave: Vec5 = param((0.0,) * 5, "initial body velocity of AUV-S (FRD)", unit=_TWIST,
                            key="slave.nu0", read_only=True)  # fmt: skip
    duration: float = param(200.0, "mission length", unit="s", lo=0.0, lo_open=True)
    plant_substeps: int = param(
        1, "RK4 steps of each plant per controller sample (plant step dt / plant_substeps)", unit="1",
        lo=1, hi=1000, read_only=True,
    )  # fmt: skip
    # Sea conditions (core/conditions.py, docs/scenarios.md): all off by default.
    seed: int = param(0, "seed of every random stream of the sea conditions (current, waves, noise)",
                      unit="1", lo=0, hi=2**31 - 1, read_only=True)  # fmt: skip
    current: Current = field(default_factory=Current)
    waves: Waves = field(default_factory=Waves)
    noise: SensorNoise = field(default_factory=SensorNoise)
    thruster_lag: ThrusterLag = field(default_factory=ThrusterLag)
    mismatch: Mismatch = field(default_factory=Mismatch)
    # Navigation (core/navigation/, docs/navigation.md): sensors and each vehicle's estimator, off by default.
    sensors: Sensors = field(default_factory=Sensors)
    navigation: Navigation = field(default_factory=Navigation)
    docking: DockingParams = field(default_factory=DockingParams)
    # AUV-S's thrusters (core/actuation, docs/thrusters.md): none by default (the body wrench as is).
    thrusters: Thrusters = field(default_factory=Thrusters)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_navigation(self.navigation, self.sensors,
                         {"master": self.noise.master.on, "slave": self.noise.slave.on}, self.dt)  # fmt: skip
        if self.thrusters.on and self.thruster_lag.on:
            raise ConfigError("thruster_lag.time_constant", "must be 0 with a thrusters.layout (each "
                              "thruster's time_constant is the lag then)")  # fmt: skip
        n = self.duration / self.dt
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ConfigError("duration", f"must be a whole number of dt ({self.dt} s), got {self.duration}")
        for key, eta in (("master.eta0", self.eta0_master), ("slave.eta0", self.eta0_slave)):
            if abs(eta[3]) >= THETA_LIMIT:
                raise ConfigError(f"{key}[3]", f"|theta| must be < {math.degrees(THETA_LIMIT):.0f} deg")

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

    def controller_model(self) -> Scenario:
        """What the controller is built from: this scenario with ``mismatch`` applied to its
        models of AUV-M and AUV-S (the plants keep the true ones); ``self`` without mismatch."""
        mm = self.mismatch
        if not (mm.master.on or mm.slave.on):
            return self
        return replace(self, master=mm.master.apply(self.master), slave=mm.slave.apply(self.slave))

    def plant_conditions(self, role: str) -> PlantConditions:
        """The sea conditions of the plant of ``role`` (``master`` or ``slave``; the lag is AUV-S's)."""
        return PlantConditions(
            role=role,
            seed=self.seed,
            current=self.current,
            waves=getattr(self.waves, role),
            noise=getattr(self.noise, role),
            lag=self.thruster_lag if role == "slave" else ThrusterLag(),
        )


def make_controller(name: str, config: ControllerConfig) -> Controller:
    """The controller called ``name`` (one of :data:`~auv_sync_ros.core.controllers.CONTROLLERS`)
    for ``config`` (a Scenario is one). The OSM-ADP variants share the ``osm_adp`` gains; the
    baselines report their s against OSM-ADP's surface and bound."""
    c, pl, dt = config, config.plants, config.dt
    if name == "osm_adp":
        return OsmAdp(c.osm_adp, pl, dt)
    if name == "adp":
        return Adp(c.adp, pl, dt, c.osm_adp)
    if name == "osm_adp_sampled":
        return OsmAdpSampled(c.osm_adp, pl, dt)
    if name == "osm_adp_fixed":
        return OsmAdp(c.osm_adp, pl, dt, name=name, learn=False)
    if name == "osm_adp_noppc":
        return OsmAdp(c.osm_adp, pl, dt, name=name, mapping=False)
    if name == "pid":
        return Pid(c.pid, pl, dt, c.osm_adp)
    if name == "smc":
        return Smc(c.smc, pl, dt, c.osm_adp)
    if name in ROBUST_CONTROLLERS:
        return make_robust(name, c.osm_adp, c.robust, pl, dt)
    raise ConfigError("controller", f"must be one of {', '.join(CONTROLLERS)}, got {name!r}")
