"""ROS-free numerical core: plants, error model, prescribed performance, OSM-ADP and ADP, metrics.

Imports only the standard library and numpy; never rclpy.

The names below are loaded on first use (PEP 562): a node process that needs ``Scenario`` does not
pay for ``simulate``, the metrics, the thruster allocation and the navigation loop at start-up
(each graph starts several node processes; issue 24).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from auv_sync_ros.core.baselines import Pid, PidParams, Smc, SmcParams
    from auv_sync_ros.core.conditions import PlantConditions, Sea, make_sea
    from auv_sync_ros.core.controllers import (
        CONTROLLERS,
        Adp,
        AdpParams,
        Controller,
        ControllerState,
        OsmAdp,
        OsmAdpParams,
        OsmAdpSampled,
        Plants,
        StepResult,
    )
    from auv_sync_ros.core.link import LinkParams, MasterChannel, MasterEstimatorParams
    from auv_sync_ros.core.metrics import compute_metrics
    from auv_sync_ros.core.performance import map_surface, rho
    from auv_sync_ros.core.scenario import PAPER_MASTER, PAPER_SLAVE, Scenario, make_controller
    from auv_sync_ros.core.sim import Trajectory, simulate, timed_simulate
    from auv_sync_ros.core.vehicle import (
        DOF_NAMES,
        THETA_LIMIT,
        VehicleParams,
        body_rhs,
        body_to_earth,
        check_state,
        earth_rhs,
        earth_terms,
        earth_to_body,
        plant_step,
        rk4_step,
    )

_MODULE_OF: dict[str, str] = {
    "Adp": "controllers",
    "AdpParams": "controllers",
    "CONTROLLERS": "controllers",
    "Controller": "controllers",
    "ControllerState": "controllers",
    "DOF_NAMES": "vehicle",
    "LinkParams": "link",
    "MasterChannel": "link",
    "MasterEstimatorParams": "link",
    "OsmAdp": "controllers",
    "OsmAdpParams": "controllers",
    "OsmAdpSampled": "controllers",
    "PAPER_MASTER": "scenario",
    "PAPER_SLAVE": "scenario",
    "Pid": "baselines",
    "PidParams": "baselines",
    "PlantConditions": "conditions",
    "Plants": "controllers",
    "Scenario": "scenario",
    "Sea": "conditions",
    "Smc": "baselines",
    "SmcParams": "baselines",
    "StepResult": "controllers",
    "THETA_LIMIT": "vehicle",
    "Trajectory": "sim",
    "VehicleParams": "vehicle",
    "body_rhs": "vehicle",
    "body_to_earth": "vehicle",
    "check_state": "vehicle",
    "compute_metrics": "metrics",
    "earth_rhs": "vehicle",
    "earth_terms": "vehicle",
    "earth_to_body": "vehicle",
    "make_controller": "scenario",
    "make_sea": "conditions",
    "map_surface": "performance",
    "plant_step": "vehicle",
    "rho": "performance",
    "rk4_step": "vehicle",
    "simulate": "sim",
    "timed_simulate": "sim",
}
"""Exported name -> the core module that defines it."""


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        # AttributeError lets ``from auv_sync_ros.core import vehicle`` fall back to the submodule.
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value  # once: later lookups do not come back here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "CONTROLLERS",
    "DOF_NAMES",
    "PAPER_MASTER",
    "PAPER_SLAVE",
    "THETA_LIMIT",
    "Adp",
    "AdpParams",
    "Controller",
    "ControllerState",
    "LinkParams",
    "MasterChannel",
    "MasterEstimatorParams",
    "OsmAdp",
    "OsmAdpParams",
    "OsmAdpSampled",
    "Pid",
    "PidParams",
    "PlantConditions",
    "Plants",
    "Scenario",
    "Sea",
    "Smc",
    "SmcParams",
    "StepResult",
    "Trajectory",
    "VehicleParams",
    "body_rhs",
    "body_to_earth",
    "check_state",
    "compute_metrics",
    "earth_rhs",
    "earth_terms",
    "earth_to_body",
    "make_controller",
    "make_sea",
    "map_surface",
    "plant_step",
    "rho",
    "rk4_step",
    "simulate",
    "timed_simulate",
]
