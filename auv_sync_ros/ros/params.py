"""ROS parameters of the nodes: selections of the one schema (``core/schema.py``).

A node's parameters are a *selection*: each ROS parameter names either a parameter of the
``Scenario`` schema (the controller's ``osm_adp.k1`` is the scenario's ``osm_adp.k1``; the slave
plant's ``vehicle.mass`` is ``slave.mass``) or a node-only setting, declared here on the
``*Settings`` value objects with the same :func:`~auv_sync_ros.core.schema.param`. Nothing about a
parameter is written here twice: its type, unit, range, description and read-only flag come
from its declaration, and so do the ``ParameterDescriptor`` (:meth:`NodeParam.descriptor`), the
shipped parameter files (:func:`params_file_text`) and ``docs/parameters.md``
(:func:`parameters_markdown`). Regenerate them with ``python -m auv_sync_ros.ros.params`` from the
repository root; ``test_nodes_params`` checks they are current.

Validation: a value is checked once at the ROS boundary by the schema's
:meth:`~auv_sync_ros.core.schema.Param.check`, at startup (:func:`declare`) and at runtime (a
node's ``on_set_parameters`` callback), giving the same one-line message as the scenario file and
``--set``; rules across fields are the value objects' own (:func:`controller_config` builds a
:class:`~auv_sync_ros.core.scenario.ControllerConfig`, whose constructors check ``rho_inf <
rho0``). Every failure is a :class:`~auv_sync_ros.errors.ParameterError`: the nodes print it as one
line and exit 2.

Descriptors carry the constraint as text (``additional_constraints``) and, for read-only
parameters, a ``FloatingPointRange``/``IntegerRange`` too. A tunable parameter has no ROS range on
purpose: rclpy applies a range before the node's callback and answers with its own wording, so
the refusal of ``osm_adp.k1 = -1`` would not be the schema's message.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from auv_sync_ros.core import CONTROLLERS, OsmAdpParams, Scenario, VehicleParams
from auv_sync_ros.core.actuation.thrusters import Thrusters, layout_from_mapping
from auv_sync_ros.core.conditions import PlantConditions
from auv_sync_ros.core.navigation import EstimatorParams, VehicleSensors
from auv_sync_ros.core.scenario import ControllerConfig
from auv_sync_ros.core.schema import Leaf, Param, build, leaves, param
from auv_sync_ros.core.standoff import DockingParams, StandoffParams, offset_problem
from auv_sync_ros.errors import ConfigError, ParameterError
from auv_sync_ros.interface import topics as T
from auv_sync_ros.ros.markers import MarkersSettings

LOCKSTEP_WINDOW = 40
"""How many samples a lockstep plant may run ahead of ``/clock``.

The master, whose input is fixed, runs that far ahead of the slave; the controller and the
monitor keep its states until the slave's partner arrives (hence :data:`LOCKSTEP_WINDOW_MAX`).

The plants step on the command, not on the clock, so the clock is off the loop's critical path;
the window keeps it from falling arbitrarily behind (and lets a paused clock stop the loop).
It must exceed the clock's ``lockstep_publish_every`` (the clock lags by up to that many samples
between two messages); twice that leaves room for scheduling hiccups.
"""

LOCKSTEP_WINDOW_MAX = 1000
"""Largest ``lockstep_window``: the controller keeps that many unpaired states of one stream."""


COMMAND_HOLD_S = 1.5e-3
"""Realtime: the launcher's ``command_hold`` of the controller (at most a quarter of a sample period;
ros/pacing.py, docs/performance.md): the command goes out this long after the earliest recent ready
time, so the hops' spread (p99 0.9-1.8 ms on the idle machine) lands before it and the
state-to-command latency stays within 2 ms (p99 1.65-1.68 ms measured with it)."""


LOCKSTEP_PUBLISH_EVERY = 20
"""The lockstep clock publishes every 20th sample (0.2 s of sim time at dt = 0.01 s).

Every node reads ``/clock``, so each clock message wakes every process at the moment the loop needs
the CPU; simulators do the same (gazebo_ros publishes /clock at 10 Hz by default). The measured
trade-off is in docs/performance.md, "Measurement notes".
"""

_MODES = ("lockstep", "realtime")
CONVENTIONS = ("ned_frd", "enu_flu")
"""Axis conventions of an input or output: the paper's NED earth / FRD body frames, or REP-103's
ENU / FLU (robot_localization, nav2, most drivers); ``ros/conversions.py`` converts."""
_CONV = "ned_frd: the paper's NED earth, FRD body axes; enu_flu: REP-103's ENU earth, FLU body axes"


# ---------------------------------------------------------------------------------------------
# Node-only settings (no counterpart in the scenario): declared once, like the scenario's.


@dataclass(frozen=True)
class PlantSettings:
    """Parameters of the plant node that are not the scenario's."""

    role: str = param(
        "master", "which vehicle: master (AUV-M, fixed input) or slave (AUV-S, commanded)",
        choices=("master", "slave"), read_only=True,
    )  # fmt: skip
    time_mode: str = param(
        "realtime", "lockstep: step from t_k to t_k+1 on the command stamped t_k and publish at once; "
        "realtime: publish t_k when the clock reaches it, holding the last command",
        choices=_MODES, read_only=True,
    )  # fmt: skip
    duration: float = param(
        0.0, "lockstep: time of the last state published; 0 runs until stopped", unit="s",
        lo=0.0, hi=1e7, read_only=True,
    )  # fmt: skip
    lockstep_window: int = param(
        LOCKSTEP_WINDOW, "lockstep: samples a published state may be ahead of /clock", unit="1",
        lo=1, hi=LOCKSTEP_WINDOW_MAX, read_only=True,
    )  # fmt: skip
    frame_id: str = param(
        T.FRAME_WORLD, "header.frame_id of the odometry: the earth frame", read_only=True
    )
    child_frame_id: str = param(
        T.FRAME_MASTER, "child_frame_id of the odometry: the body frame of the twist (default per role)",
        read_only=True,
    )  # fmt: skip
    odom_convention: str = param("ned_frd", f"axes of the published odometry ({_CONV})",
                                 choices=CONVENTIONS, read_only=True)  # fmt: skip
    wrench_convention: str = param("ned_frd", f"axes of the received wrench command ({_CONV})",
                                   choices=CONVENTIONS, read_only=True)  # fmt: skip


@dataclass(frozen=True)
class MasterInput:
    """What a node that reads AUV-M's odometry requires of it (controller, monitor, link)."""

    master_frame_id: str = param(T.FRAME_WORLD, "header.frame_id the master's odometry must have",
                                 read_only=True)  # fmt: skip
    master_child_frame_id: str = param(T.FRAME_MASTER, "child_frame_id the master's odometry must have",
                                       read_only=True)  # fmt: skip
    master_convention: str = param("ned_frd", f"axes of the master's odometry ({_CONV})",
                                   choices=CONVENTIONS, read_only=True)  # fmt: skip


@dataclass(frozen=True)
class PairInputs(MasterInput):
    """What a node that reads both odometries requires of them (controller, monitor)."""

    slave_frame_id: str = param(T.FRAME_WORLD, "header.frame_id the slave's odometry must have",
                                read_only=True)  # fmt: skip
    slave_child_frame_id: str = param(T.FRAME_SLAVE, "child_frame_id the slave's odometry must have",
                                      read_only=True)  # fmt: skip
    slave_convention: str = param("ned_frd", f"axes of the slave's odometry ({_CONV})",
                                  choices=CONVENTIONS, read_only=True)  # fmt: skip


@dataclass(frozen=True)
class ControllerSettings(PairInputs):
    """Parameters of the controller node that are not the scenario's."""

    controller: str = param(
        "osm_adp", "controller: osm_adp (OSM-ADP, Section 3.2), adp (baseline, 3.1), osm_adp_sampled, "
        "osm_adp_fixed, osm_adp_noppc, pid, smc, osm_adp_robust[_no_dob|_no_filter|_no_gain_cap|_no_pitch|"
        "_no_widen] (docs/sampled-osm-adp.md, docs/tuning.md, docs/robust-at-sea.md)",
        choices=CONTROLLERS, read_only=True,
    )  # fmt: skip
    state_timeout: float = param(
        0.05, "a state older than this (ROS time) stops the controller: zero wrench, adaptation "
        "frozen, ERROR on /diagnostics", unit="s", lo=1e-3, hi=10.0,
    )  # fmt: skip
    watchdog_rate: float = param(
        100.0, "rate of the staleness check on ROS time", unit="Hz", lo=1.0, hi=1000.0, read_only=True
    )
    wrench_frame_id: str = param(T.FRAME_SLAVE, "header.frame_id of the published wrench command",
                                 read_only=True)  # fmt: skip
    wrench_convention: str = param("ned_frd", f"axes of the published wrench command ({_CONV})",
                                   choices=CONVENTIONS, read_only=True)  # fmt: skip
    autostart: bool = param(
        True, "configure and activate at startup (the managed node's transitions done by itself); "
        "false: wait unconfigured for controller/change_state (docs/operations.md)", read_only=True,
    )  # fmt: skip
    command_hold: float = param(
        0.0, "realtime: publish each sample's command this long (wall time) after the earliest any of the "
        "last 200 samples' commands was ready, on the samples' phase, so its period is a timer's, not the "
        "hops' (ros/pacing.py); a later one goes out at once. 0: publish as soon as computed (lockstep)",
        unit="s", lo=0.0, hi=0.1, read_only=True,
    )  # fmt: skip
    rtf: float = param(
        1.0, "realtime: the clock's real-time factor (a sample lasts dt / rtf of wall time)",
        unit="1", lo=0.01, hi=1000.0, read_only=True,
    )  # fmt: skip


@dataclass(frozen=True)
class MonitorSettings(PairInputs):
    """Parameters of the monitor node that are not the scenario's (it applies none at runtime)."""

    envelope_warn: float = param(
        0.8, "WARN when max |s_i|/rho_i reaches this", unit="1", lo=0.0, hi=1.0, read_only=True
    )
    infeasible_window: float = param(
        10.0, "window of the envelope-infeasible rule (after rho converged; docs/robust-at-sea.md)",
        unit="s", lo=0.1, hi=3600.0, read_only=True,
    )  # fmt: skip
    infeasible_share: float = param(
        0.1, "the envelope is infeasible (WARN, not ERROR) when violated in more than this share of "
        "the window's samples", unit="1", lo=0.0, hi=1.0, read_only=True,
    )  # fmt: skip
    state_timeout: float = param(
        0.05, "an input older than this (ROS time) is stale: ERROR", unit="s", lo=1e-3, hi=10.0,
        read_only=True,
    )  # fmt: skip
    diagnostics_period: float = param(
        1.0, "period of /diagnostics on ROS time", unit="s", lo=0.01, hi=60.0, read_only=True
    )


@dataclass(frozen=True)
class FoxgloveSettings:
    """Parameters of the foxglove node (the live view: nothing here reaches the control loop)."""

    host: str = param("127.0.0.1", "address the WebSocket server binds (loopback unless asked)",
                      read_only=True)  # fmt: skip
    port: int = param(8765, "TCP port of the WebSocket server (0: any free one)", unit="1", lo=0,
                      hi=65535, read_only=True)  # fmt: skip


@dataclass(frozen=True)
class AllocatorSettings:
    """Parameters of the allocator node that are not the scenario's."""

    out_of_service: str = param(
        "", "thrusters taken out of service at runtime, comma-separated indices or names (e.g. '1,4'): the "
        "allocation re-plans without them from the next sample and commands them 0 N",
    )  # fmt: skip
    stuck: str = param(
        "", "thrusters stuck at a thrust at runtime, INDEX_OR_NAME:THRUST_N comma-separated (e.g. "
        "'4:10, stern_port:-5'): the allocation holds them at that thrust (its wrench a known "
        "contribution) and re-plans the others from the next sample",
    )  # fmt: skip
    wrench_convention: str = param("ned_frd", f"axes of the received wrench command and of wrench_allocated "
                                   f"({_CONV}); the thrusts are per thruster, along its direction",
                                   choices=CONVENTIONS, read_only=True)  # fmt: skip
    wrench_frame_id: str = param(T.FRAME_SLAVE, "header.frame_id of wrench_allocated (AUV-S's body frame)",
                                 read_only=True)  # fmt: skip
    per_thruster_topics: bool = param(
        True, "also publish each thruster's command on auv_s/thrusters/<name>/cmd_thrust (std_msgs/Float64, "
        "N: the Gazebo Thruster plugin's input)", read_only=True,
    )  # fmt: skip
    diagnostics_period: float = param(
        1.0, "period of /diagnostics on ROS time", unit="s", lo=0.01, hi=60.0, read_only=True
    )


@dataclass(frozen=True)
class ClockSettings:
    """Parameters of the clock node that are not the scenario's."""

    mode: str = param(
        "realtime", "lockstep: t follows the loop (t_k once the monitor's /sync/progress reached t_k); "
        "realtime: t follows wall time x rtf", choices=_MODES, read_only=True,
    )  # fmt: skip
    rtf: float = param(1.0, "real-time factor of realtime mode", unit="1", lo=0.01, hi=1000.0, read_only=True)
    duration: float = param(
        0.0, "last time published; 0 runs until stopped", unit="s", lo=0.0, hi=1e7, read_only=True
    )
    paused: bool = param(
        False,
        "hold the time; the launcher starts the clock paused and unpauses it once the graph is connected",
    )
    stall_timeout: float = param(
        0.0, "lockstep: exit 1 if no step completes for this long (wall time); 0 = wait forever", unit="s",
        lo=0.0, hi=3600.0, read_only=True,
    )  # fmt: skip
    exit_at_end: bool = param(True, "exit 0 after publishing the last time", read_only=True)
    lockstep_publish_every: int = param(
        LOCKSTEP_PUBLISH_EVERY,
        "lockstep: publish every n-th sample's time, and the last (1 = every sample); "
        "must be below the plants' lockstep_window",
        unit="1", lo=1, hi=1000, read_only=True,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# One ROS parameter of one node.


@dataclass(frozen=True)
class NodeParam:
    """One ROS parameter of a node: its ROS name, its schema declaration and its default.

    Attributes
    ----------
    name : str
        ROS name (dots for nesting, e.g. ``osm_adp.rho_inf``).
    param : Param
        The declaration (from the scenario schema or a ``*Settings`` class).
    default : bool, int, float, str or list of float
        Default value in the ROS type (vectors as lists).
    source : str
        The scenario key it selects (``slave.mass``), empty for a node-only setting.
    read_only : bool
        Refused by ``set_parameters`` at runtime.
    """

    name: str
    param: Param
    default: Any
    source: str = ""
    read_only: bool = True

    def check(self, value: Any) -> Any:
        """``value`` checked by the schema (ROS form: lists for vectors), else ParameterError."""
        try:
            v = self.param.check(self.name, value)
        except ConfigError as exc:
            raise ParameterError(exc.key, exc.constraint) from None
        return list(v) if isinstance(v, tuple) else v

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor declared for this parameter."""
        p = self.param
        d = ParameterDescriptor(
            description=f"{p.description} ({p.unit})" if p.unit else p.description,
            additional_constraints=p.constraint(),
            read_only=self.read_only,
        )
        if self.read_only and p.kind == "int" and (p.lo is not None or p.hi is not None):
            lo = int(p.lo) if p.lo is not None else -(2**62)
            hi = int(p.hi) if p.hi is not None else 2**62
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        elif self.read_only and p.kind == "float" and (p.lo is not None or p.hi is not None):
            lo_f = float(p.lo) if p.lo is not None else -1e300
            hi_f = float(p.hi) if p.hi is not None else 1e300
            d.floating_point_range = [FloatingPointRange(from_value=lo_f, to_value=hi_f, step=0.0)]
        return d


_SCENARIO: dict[str, Leaf] = {leaf.path: leaf for leaf in leaves(Scenario)}


def _ros(value: Any) -> Any:
    return [float(x) for x in value] if isinstance(value, tuple) else value


def _select(sc: Scenario, name: str, path: str, *, tunable: bool = False) -> NodeParam:
    """ROS parameter ``name`` = the scenario's ``path``; tunable only if the node applies it at
    runtime and the schema allows it."""
    leaf = _SCENARIO[path]
    return NodeParam(name, leaf.param, _ros(leaf.get(sc)), path, not tunable or leaf.param.read_only)


def _settings(cls: type[Any], **defaults: Any) -> list[NodeParam]:
    """The node-only parameters of ``cls``, with optional per-run defaults."""
    return [
        NodeParam(
            leaf.path, leaf.param, _ros(defaults.get(leaf.path, leaf.default)), "", leaf.param.read_only
        )
        for leaf in leaves(cls)
    ]


def _vehicle(sc: Scenario, ros_prefix: str, vehicle: str) -> list[NodeParam]:
    return [
        _select(sc, f"{ros_prefix}{p[len(vehicle) + 1 :]}", p)
        for p, leaf in _SCENARIO.items()
        if leaf.attrs[0] == vehicle
    ]


def _group(
    sc: Scenario, group: str, fields: Iterable[str] | None = None, *, tunable: bool
) -> list[NodeParam]:
    return [
        _select(sc, p, p, tunable=tunable)
        for p in _SCENARIO
        if p.startswith(f"{group}.") and (fields is None or p.split(".", 1)[1] in fields)
    ]


# ---------------------------------------------------------------------------------------------
# The selections.


_BODY_FRAME = {"master": T.FRAME_MASTER, "slave": T.FRAME_SLAVE}


def plant_specs(sc: Scenario, role: str) -> list[NodeParam]:
    """Parameters of the plant node for ``role`` (``master`` or ``slave``); defaults from ``sc``."""
    return [
        *_settings(PlantSettings, role=role, duration=sc.duration, child_frame_id=_BODY_FRAME[role]),
        _select(sc, "dt", "dt"),
        _select(sc, "plant_substeps", "plant_substeps"),
        *_vehicle(sc, "vehicle.", role),
        _select(sc, "initial_eta", f"{role}.eta0"),
        _select(sc, "initial_nu", f"{role}.nu0"),
        _select(sc, "body_input", "master.input"),  # used by the master only
        _select(sc, "wrench_limit", "wrench_limit"),  # the slave refuses larger commands
        *_conditions(sc, role),
        *_sensors(sc, role),
        *(_thrusters(sc, _PLANT_THRUSTERS) if role == "slave" else ()),  # the slave's thrusters
    ]


def _sensors(sc: Scenario, role: str) -> list[NodeParam]:
    """The vehicle's navigation sensors (core/navigation/sensors.py) as ``sensors.<sensor>.*``."""
    src = f"sensors.{role}."
    return [_select(sc, "sensors." + p[len(src) :], p) for p in _SCENARIO if p.startswith(src)]


def plant_sensors(values: dict[str, Any], role: str) -> VehicleSensors:
    """The VehicleSensors of a plant (or estimator) node from its declared values."""
    sources = {s.name: s.source for s in _sensors(Scenario(), role)}
    attrs = {_SCENARIO[sources[k]].attrs: v for k, v in values.items() if k in sources}
    sensors: VehicleSensors = getattr(_build(Scenario, attrs, None).sensors, role)
    return sensors


_PLANT_THRUSTERS = ("layout", "failures")


def _thrusters(sc: Scenario, fields: Iterable[str] | None = None) -> list[NodeParam]:
    """The scenario's ``thrusters.*`` (core/actuation; ``thrusters.layout`` a layout file in a node)."""
    return _group(sc, "thrusters", fields, tunable=False)


def allocator_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the allocator node: the layout, method, weights, scheduled failures, the
    controller's wrench limit (larger commands are refused) and dt (failures are per sample)."""
    return [
        _select(sc, "dt", "dt"),
        _select(sc, "wrench_limit", "wrench_limit"),
        *_thrusters(sc),
        *_settings(AllocatorSettings),
    ]


def thrusters_config(values: dict[str, Any]) -> Thrusters:
    """The :class:`~auv_sync_ros.core.actuation.thrusters.Thrusters` of a node's declared values, its
    layout read from the file ``thrusters.layout`` names (a node reads a file: the launcher turns a
    library name into its file); ParameterError naming the key on any problem."""
    kw: dict[str, Any] = {k.split(".", 1)[1]: tuple(v) if isinstance(v, list) else v
                          for k, v in values.items() if k.startswith("thrusters.")}  # fmt: skip
    try:
        if kw.get("layout", "none") == "none":
            return Thrusters(**kw)
        path = Path(kw["layout"])
        if not path.is_file():
            raise ConfigError("thrusters.layout", f"{path}: no such layout file (nodes read a file; "
                                                  "`auv-sync launch` resolves library names)")  # fmt: skip
        import yaml

        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError("thrusters.layout", f"{path}: cannot read the layout ({exc})") from None
        return Thrusters(**kw, spec=layout_from_mapping(data, path.stem, str(path)))
    except ConfigError as exc:
        raise ParameterError(exc.key, exc.constraint) from None


def _conditions(sc: Scenario, role: str) -> list[NodeParam]:
    """The plant's sea conditions (core/conditions.py): the ocean, its own waves and noise, the lag."""
    groups = [("current.", "current."), (f"waves.{role}.", "waves."), (f"noise.{role}.", "noise.")]
    if role == "slave":
        groups.append(("thruster_lag.", "thruster_lag."))
    return [_select(sc, "seed", "seed")] + [
        _select(sc, ros + p[len(src) :], p) for src, ros in groups for p in _SCENARIO if p.startswith(src)
    ]


def plant_conditions(values: dict[str, Any], role: str) -> PlantConditions:
    """The PlantConditions of a plant node from its declared values (the scenario's rules applied)."""
    sources = {s.name: s.source for s in _conditions(Scenario(), role)}
    attrs = {_SCENARIO[sources[k]].attrs: v for k, v in values.items() if k in sources}
    return _build(Scenario, attrs, None).plant_conditions(role)


def controller_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the controller node; defaults from ``sc``. Gains are tunable at runtime."""
    model = sc.controller_model()  # the controller's models of the vehicles (mismatch applied)
    return [
        *_settings(ControllerSettings),
        _select(sc, "dt", "dt"),
        *_vehicle(model, "master.", "master"),
        *_vehicle(model, "slave.", "slave"),
        _select(sc, "master_input", "master.input"),
        _select(sc, "wrench_limit", "wrench_limit"),
        *_group(sc, "osm_adp", tunable=True),
        *_group(sc, "adp", tunable=True),
        *_group(sc, "pid", tunable=True),
        *_group(sc, "smc", tunable=True),
        *_group(sc, "robust", tunable=True),
        # Whether AUV-M comes over the link node (core/link.needs_channel): then master_accel if measured.
        _select(sc, "master_knowledge", "master_knowledge"),
        _select(sc, "link.enabled", "link.enabled"),
        # The standoff (core/standoff.py): the goal tunable, its schedule and shaping fixed.
        _select(sc, "offset", "offset", tunable=True),
        *_group(sc, "standoff", tunable=False),
    ]


MONITOR_GAINS = ("K", "rho0", "rho_inf", "mu")
"""The OSM-ADP gains the monitor keeps its own copy of (surface and bound, an independent check)."""


def monitor_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the monitor node: its copy of the surface and bound, the saturation limit."""
    return [
        *_group(sc, "osm_adp", MONITOR_GAINS, tunable=False),
        _select(sc, "wrench_limit", "wrench_limit"),
        *_settings(MonitorSettings),
        # Its own copy of the standoff schedule (it follows auv_s/sync/offset) and the docking check.
        _select(sc, "dt", "dt"),
        _select(sc, "offset", "offset"),
        *_group(sc, "standoff", tunable=False),
        *_group(sc, "docking", tunable=False),
    ]


def clock_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the clock node."""
    return [*_settings(ClockSettings, duration=sc.duration), _select(sc, "dt", "dt")]


def markers_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the markers node (the 3-D view: display only, no scenario value)."""
    return _settings(MarkersSettings)


def link_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the link node (core/link.py): the link, the estimator, the knowledge, dt."""
    return [
        _select(sc, "dt", "dt"),
        _select(sc, "master_knowledge", "master_knowledge"),
        *_group(sc, "link", tunable=False),
        *_group(sc, "master_estimator", tunable=False),
        *_settings(MasterInput),
    ]


@dataclass(frozen=True)
class EstimatorSettings:
    """Parameters of the estimator node that are not the scenario's (robot_localization's names)."""

    role: str = param("master", "which vehicle's sensors it fuses: master (AUV-M) or slave (AUV-S)",
                      choices=("master", "slave"), read_only=True)  # fmt: skip
    world_frame: str = param(T.FRAME_WORLD, "header.frame_id of the odometry (the earth frame)",
                             read_only=True)  # fmt: skip
    base_link_frame: str = param(T.FRAME_MASTER, "child_frame_id of the odometry: the body frame (per role)",
                                 read_only=True)  # fmt: skip
    odom_convention: str = param("ned_frd", f"axes of the published odometry ({_CONV})", choices=CONVENTIONS,
                                 read_only=True)  # fmt: skip
    sensor_convention: str = param("ned_frd", f"axes of the sensor messages ({_CONV})", choices=CONVENTIONS,
                                   read_only=True)  # fmt: skip
    wrench_convention: str = param("ned_frd", f"axes of the wrench command, slave ({_CONV})",
                                   choices=CONVENTIONS, read_only=True)  # fmt: skip
    time_mode: str = param(
        "realtime", "lockstep: AUV-S's filter waits for the command stamped t_k-1; realtime: it holds the "
        "last command once its plant is two samples further without it", choices=_MODES, read_only=True,
    )  # fmt: skip


def estimator_specs(sc: Scenario, role: str) -> list[NodeParam]:
    """Parameters of the estimator node of ``role``: its filter (``navigation.<role>.*`` under their
    robot_localization names), its sensors, its model (the controller's copy), its start."""
    model = sc.controller_model()
    src = f"navigation.{role}."
    return [
        *_settings(EstimatorSettings, role=role, base_link_frame=_BODY_FRAME[role]),
        _select(sc, "dt", "dt"),
        *[_select(sc, p[len(src) :], p) for p in _SCENARIO if p.startswith(src)],
        *_sensors(sc, role),
        *_vehicle(model, "vehicle.", role),
        _select(sc, "initial_eta", f"{role}.eta0"),
        _select(sc, "initial_nu", f"{role}.nu0"),
        _select(sc, "body_input", "master.input"),  # AUV-M's own command (model-aided)
        _select(sc, "seed", "seed"),
        # With the relative fix AUV-S's frame is AUV-M as the link gives it (/auv_s/master_link).
        _select(sc, "link.enabled", "link.enabled"),
    ]


def estimator_params(values: dict[str, Any], role: str) -> EstimatorParams:
    """The EstimatorParams of an estimator node from its declared values (messages name the ROS names)."""
    src = f"navigation.{role}."
    names = {p[len(src) :] for p in _SCENARIO if p.startswith(src)}
    est: EstimatorParams = _build(EstimatorParams, {(k,): v for k, v in values.items() if k in names}, None)
    return est


def foxglove_specs(sc: Scenario) -> list[NodeParam]:
    """Parameters of the foxglove node (the live view's server)."""
    return _settings(FoxgloveSettings)


NODES = ("plant", "controller", "monitor", "clock", "markers", "link", "allocator", "foxglove",
         "estimator")


def node_specs(sc: Scenario, node: str, role: str = "master") -> list[NodeParam]:
    """Parameters of ``node`` (one of :data:`NODES`) for scenario ``sc``."""
    if node == "plant":
        return plant_specs(sc, role)
    if node == "estimator":
        return estimator_specs(sc, role)
    tables = {"controller": controller_specs, "monitor": monitor_specs, "clock": clock_specs,
              "markers": markers_specs, "link": link_specs, "allocator": allocator_specs,
              "foxglove": foxglove_specs}  # fmt: skip
    if node not in tables:
        raise ValueError(f"unknown node {node!r}")
    return tables[node](sc)


# Without a scenario's selections: this module is imported by every node process at start-up.
PLANT_ROLE = _settings(PlantSettings)[0]
"""The plant's ``role`` (``plant_specs(sc, "master")[0]``), declared before the rest (whose
defaults depend on it)."""
ESTIMATOR_ROLE = _settings(EstimatorSettings)[0]
"""The estimator's ``role`` (``estimator_specs(sc, "master")[0]``), declared first as the plant's."""


@functools.cache
def _controller_sources() -> dict[str, str]:
    return {s.name: s.source for s in controller_specs(Scenario()) if s.source}


# ---------------------------------------------------------------------------------------------
# Declaring and reading.


def declare(node: Node, specs: Iterable[NodeParam]) -> dict[str, Any]:
    """Declare every parameter on ``node`` and return the checked values (ParameterError on bad input)."""
    values: dict[str, Any] = {}
    for spec in specs:
        if node.has_parameter(spec.name):  # declared ahead (the plant's role)
            values[spec.name] = spec.check(node.get_parameter(spec.name).value)
            continue
        given = getattr(node, "_parameter_overrides", {}).get(spec.name)
        try:
            p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException):
            if given is not None:
                spec.check(given.value)  # the schema's message for the value given, if it has one
            kind = {"vector": "list of doubles (write 1.0, not 1)", "float": "double (write 1.0, not 1)"}
            raise ParameterError(
                spec.name, f"must be a {kind.get(spec.param.kind, spec.param.kind)}"
            ) from None
        values[spec.name] = spec.check(p.value)
    return values


def vehicle(values: dict[str, Any], prefix: str) -> VehicleParams:
    """VehicleParams from declared values ``<prefix><field>`` (messages name ``<prefix><field>``)."""
    attrs = {leaf.attrs: values[prefix + leaf.path] for leaf in leaves(VehicleParams)}
    attrs[("name",)] = prefix.rstrip(".")
    return _build(VehicleParams, attrs, None)


def standoff(values: dict[str, Any]) -> tuple[tuple[float, ...], StandoffParams]:
    """The offset and the StandoffParams of a node's declared ``offset`` and ``standoff.*`` values."""
    attrs = {leaf.attrs: values[f"standoff.{leaf.path}"] for leaf in leaves(StandoffParams)}
    sp = _build(StandoffParams, attrs, None)
    problem = offset_problem(values["offset"], sp.min_distance)
    if problem:
        raise ParameterError("offset", problem)
    return tuple(float(v) for v in values["offset"]), sp


def docking(values: dict[str, Any]) -> DockingParams:
    """DockingParams from the declared ``docking.*`` values."""
    attrs = {leaf.attrs: values[f"docking.{leaf.path}"] for leaf in leaves(DockingParams)}
    return _build(DockingParams, attrs, None)


def osm_adp(values: dict[str, Any]) -> OsmAdpParams:
    """OsmAdpParams from the ``osm_adp.*`` values given (the others keep the paper's)."""
    attrs = {leaf.attrs: values[f"osm_adp.{leaf.path}"] for leaf in leaves(OsmAdpParams)
             if f"osm_adp.{leaf.path}" in values}  # fmt: skip
    return _build(OsmAdpParams, attrs, OsmAdpParams())


def controller_config(values: dict[str, Any]) -> ControllerConfig:
    """The ControllerConfig a controller node runs, from its declared values (its rules applied)."""
    sources = _controller_sources()
    attrs = {_SCENARIO[sources[k]].attrs: v for k, v in values.items() if k in sources}
    return _build(ControllerConfig, attrs, None)


@functools.cache
def _link_sources() -> dict[str, str]:
    return {s.name: s.source for s in link_specs(Scenario()) if s.source}  # node-only ones aside


def link_config(values: dict[str, Any]) -> ControllerConfig:
    """The ControllerConfig whose link, estimator and knowledge a link node runs (its rules applied:
    a link faster than 1/dt is refused naming ``link.rate``)."""
    sources = _link_sources()
    attrs = {_SCENARIO[sources[k]].attrs: v for k, v in values.items() if k in sources}
    return _build(ControllerConfig, attrs, None)


def _build(cls: type[Any], attrs: dict[tuple[str, ...], Any], base: Any) -> Any:
    try:
        return build(cls, attrs, base)
    except ConfigError as exc:
        raise ParameterError(exc.key, exc.constraint) from None


# ---------------------------------------------------------------------------------------------
# Parameter files (the launcher's generated YAML and config/*.yaml) and docs/parameters.md.


def scenario_values(sc: Scenario, node: str, *, role: str = "master") -> dict[str, Any]:
    """Parameter values of ``node`` (plant, controller, monitor, clock or link) for scenario ``sc``."""
    return {s.name: s.default for s in node_specs(sc, node, role)}


def nest(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted names to the nested mapping of a ROS 2 parameters file."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        cur = out
        parts = key.split(".")
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = value
    return out


def params_document(values: dict[str, Any], use_sim_time: bool = False) -> dict[str, Any]:
    """A ROS 2 parameters file body: ``{"/**": {"ros__parameters": ...}}`` (matches any node name)."""
    body = nest(values)
    body.setdefault("use_sim_time", use_sim_time)
    return {"/**": {"ros__parameters": body}}


PARAMS_FILES: dict[str, tuple[str, str]] = {
    "plant_master.yaml": ("plant", "master"),
    "plant_slave.yaml": ("plant", "slave"),
    "controller.yaml": ("controller", ""),
    "monitor.yaml": ("monitor", ""),
    "clock.yaml": ("clock", ""),
    "markers.yaml": ("markers", ""),
    "link.yaml": ("link", ""),
    "allocator.yaml": ("allocator", ""),
    "foxglove.yaml": ("foxglove", ""),
    "estimator_master.yaml": ("estimator", "master"),
    "estimator_slave.yaml": ("estimator", "slave"),
}
"""The ROS 2 parameter files shipped in ``config/``: file name -> (node, role)."""


def params_file_text(sc: Scenario, filename: str) -> str:
    """Text of one shipped parameters file for ``sc`` (``config/<filename>``)."""
    import yaml

    node, role = PARAMS_FILES[filename]
    values = scenario_values(sc, node, role=role or "master")
    header = (
        f"# ROS 2 parameters of the {node} node{f' (role {role})' if role else ''}: the paper's scenario.\n"
        f"# Usage: ros2 run auv_sync_ros {node} --ros-args --params-file config/{filename}\n"
        "# Generated by `python -m auv_sync_ros.ros.params` from the schema; test_nodes_params checks it.\n"
        "# use_sim_time: false (wall time, the ROS default); the launcher sets it true (/clock).\n"
    )
    doc = params_document(values, use_sim_time=False)
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def _text(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return f"[{', '.join(f'{v:g}' for v in value)}]" if len(set(value)) > 1 else f"{value[0]:g} (each)"
    return str(value).lower() if isinstance(value, bool) else str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(columns: tuple[str, ...], rows: Iterable[dict[str, str]]) -> list[str]:
    """A markdown table of ``columns`` (cells escaped; name and scenario key as code)."""
    out = ["| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    for row in rows:
        cells = [
            f"`{row[c]}`" if c in ("name", "scenario key") and row[c] else _cell(row[c]) for c in columns
        ]
        out.append("| " + " | ".join(cells) + " |")
    return out


def _row(name: str, p: Param, default: Any, **extra: str) -> dict[str, str]:
    return {"name": name, "type": p.type_text(), "unit": p.unit, "constraint": p.constraint(),
            "default": _text(default), "description": p.description, **extra}  # fmt: skip


def _file_order(paths: Iterable[str]) -> list[str]:
    """Top-level keys first, then each group's keys together (the layout of a scenario file)."""
    paths = list(paths)
    groups = list(dict.fromkeys(p.split(".")[0] for p in paths if "." in p))
    return sorted(paths, key=lambda p: groups.index(p.split(".")[0]) + 1 if "." in p else 0)


def parameters_markdown(sc: Scenario | None = None) -> str:
    """Text of ``docs/parameters.md``: the scenario file's keys and every node's parameters."""
    sc = sc or Scenario()
    lines = [
        "# Parameters",
        "",
        "Generated from the schema (`auv_sync_ros/core/schema.py` and the value objects that declare",
        "their parameters) by `python -m auv_sync_ros.ros.params`; `test_nodes_params` checks it is",
        "current (run it after adding or changing a parameter).",
        "",
        "Adding a parameter is one declaration, on the field of the value object it belongs to:",
        "",
        "```python",
        "# auv_sync_ros/core/controllers.py, class OsmAdpParams",
        'k1: float = param(0.5, "learning rate of the weight law, Eq. (31)", unit="1", lo=0.0, hi=1e6)',
        "```",
        "",
        "A field of `Scenario` (or of a value object nested in it) is a scenario-file and `--set` key at",
        "once, checked with the message every boundary gives (`osm_adp.k1: must be in [0, 1e+06], got",
        "-1.0`). A node that needs it selects it in `auv_sync_ros/ros/params.py` (`controller_specs`",
        "selects all of `osm_adp.*`, so a new gain is a controller parameter without further code); a",
        "node-only parameter is declared the same way on that node's `*Settings` class there.",
        "",
        "Vectors are in DOF order x, y, z, theta, psi (units per element). Constraints apply to every",
        "element of a vector; rules across fields (rho_inf < rho0, buoyancy = weight, duration a",
        "whole number of dt, |theta0| < 85 deg) are checked by the value objects.",
        "",
        "## Scenario file and `--set` keys",
        "",
        "`config/paper_scenario.yaml` holds the paper's values; `--set KEY=VALUE` or `KEY[i]=VALUE`.",
        "",
        *_table(
            ("name", "type", "unit", "constraint", "default", "description"),
            (_row(p, _SCENARIO[p].param, _SCENARIO[p].get(sc)) for p in _file_order(_SCENARIO)),
        ),
    ]
    for node in NODES:
        specs = node_specs(sc, node, "slave")
        note = " (role slave; role master selects `master.*`)" if node == "plant" else ""
        lines += ["", f"## Node `{node}`{note}", ""]
        lines += _table(
            ("name", "type", "unit", "constraint", "default", "runtime", "description", "scenario key"),
            (_row(s.name, s.param, s.default, runtime="read-only" if s.read_only else "tunable",
                  **{"scenario key": s.source}) for s in specs),
        )  # fmt: skip
    return "\n".join(lines) + "\n"


def generated_files(root: Path) -> dict[Path, str]:
    """Every file generated from the schema, by path under the repository ``root``."""
    sc = Scenario()
    out = {root / "config" / name: params_file_text(sc, name) for name in PARAMS_FILES}
    out[root / "docs" / "parameters.md"] = parameters_markdown(sc)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m auv_sync_ros.ros.params [--check] [--root DIR]``: regenerate (or check) the files."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m auv_sync_ros.ros.params", description=main.__doc__)
    ap.add_argument("--root", type=Path, default=Path.cwd(), help="repository root (default: .)")
    ap.add_argument("--check", action="store_true", help="exit 1 if a file is not current, write nothing")
    args = ap.parse_args(argv)
    stale = [p for p, text in generated_files(args.root).items()
             if not p.exists() or p.read_text(encoding="utf-8") != text]  # fmt: skip
    if args.check:
        for p in stale:
            print(f"not current: {p}", file=sys.stderr)
        return 1 if stale else 0
    for p, text in generated_files(args.root).items():
        if p in stale:
            p.write_text(text, encoding="utf-8")
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
