"""ROS parameters of the nodes: declared from one table of specs, defaults = ``core.Scenario()``.

Every parameter gets a :class:`ParameterDescriptor` (description with units, a
``FloatingPointRange``/``IntegerRange`` for scalars, ``read_only`` for plant constants). The same
table turns a :class:`~auv_sync_ros.core.Scenario` into a ROS 2 parameters file (the launcher writes
one per node) and turns the declared values back into a Scenario, so the core's validation (for
example ``rho_inf < rho0``) applies to ROS parameters too.

Vector parameters are double arrays; ROS ranges only apply to scalars, so their elements are checked
here. Every failure is a :class:`~auv_sync_ros.errors.ParameterError` naming the parameter and
what it must satisfy: the nodes print it as one line and exit 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from auv_sync_ros.core import AdpParams, OsmAdpParams, Scenario, VehicleParams
from auv_sync_ros.errors import ConfigError, ParameterError


@dataclass(frozen=True)
class Spec:
    """One ROS parameter.

    Attributes
    ----------
    name : str
        Parameter name (dots for nesting, e.g. ``osm_adp.rho_inf``).
    default : bool, int, float, str or list of float
        Default value; its type is the parameter's type.
    description : str
        What it is, with units.
    lo, hi : float, optional
        Inclusive range of a scalar, or of every element of an array.
    positive : bool
        Strictly positive (an open lower bound at 0, which a ROS range cannot express).
    length : int, optional
        Required length of an array.
    choices : tuple of str, optional
        Allowed values of a string.
    read_only : bool
        Refused by ``set_parameters`` at runtime (plant constants, structure).
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    positive: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False

    def constraint(self) -> str:
        """Human-readable constraint, used in error messages and the docs."""
        parts = []
        if self.length is not None:
            parts.append(f"{self.length} values")
        if self.choices is not None:
            parts.append("one of " + ", ".join(self.choices))
        if self.lo is not None or self.hi is not None:
            lo = "(0" if self.positive and (self.lo is None or self.lo <= 0) else f"[{self.lo:g}"
            hi = f"{self.hi:g}]" if self.hi is not None else "inf)"
            parts.append(("each " if self.length else "") + f"in {lo}, {hi}")
        elif self.positive:
            parts.append(("each " if self.length else "") + "> 0")
        return "; ".join(parts) if parts else "any"

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor declared for this parameter."""
        d = ParameterDescriptor(
            description=self.description,
            additional_constraints=self.constraint(),
            read_only=self.read_only,
        )
        if self.length is None and not isinstance(self.default, bool):
            if isinstance(self.default, int) and (self.lo is not None or self.hi is not None):
                d.integer_range = [
                    IntegerRange(
                        from_value=int(self.lo if self.lo is not None else -(2**62)),
                        to_value=int(self.hi if self.hi is not None else 2**62),
                        step=1,
                    )
                ]
            elif isinstance(self.default, float) and (self.lo is not None or self.hi is not None):
                d.floating_point_range = [
                    FloatingPointRange(
                        from_value=float(self.lo if self.lo is not None else -1e300),
                        to_value=float(self.hi if self.hi is not None else 1e300),
                        step=0.0,
                    )
                ]
        return d

    def check(self, value: Any) -> Any:
        """Return ``value`` normalised (floats, lists) or raise :class:`ParameterError`."""
        if isinstance(self.default, str):
            if not isinstance(value, str):
                raise ParameterError(self.name, f"must be a string ({self.constraint()})")
            if self.choices is not None and value not in self.choices:
                raise ParameterError(self.name, f"must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(self.name, "must be true or false")
            return value
        if isinstance(self.default, list):
            try:
                items = [float(v) for v in value]
            except (TypeError, ValueError):
                raise ParameterError(self.name, f"must be a list of numbers ({self.constraint()})") from None
            if self.length is not None and len(items) != self.length:
                raise ParameterError(self.name, f"must have {self.length} values, got {len(items)}")
            for i, v in enumerate(items):
                self._check_scalar(f"{self.name}[{i}]", v)
            return items
        if isinstance(self.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(self.name, f"must be an integer ({self.constraint()})")
            self._check_scalar(self.name, float(value))
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(self.name, f"must be a number ({self.constraint()})")
        self._check_scalar(self.name, float(value))
        return float(value)

    def _check_scalar(self, name: str, v: float) -> None:
        if not math.isfinite(v):
            raise ParameterError(name, f"must be finite ({self.constraint()}), got {v}")
        bad = (
            (self.lo is not None and v < self.lo)
            or (self.hi is not None and v > self.hi)
            or (self.positive and v <= 0.0)
        )
        if bad:
            raise ParameterError(name, f"must be {self.constraint().split('; ')[-1]}, got {v:g}")


# ---------------------------------------------------------------------------------------------
# The tables.

_VEHICLE = (
    ("mass", "rigid-body mass m (kg)", 1),
    ("inertia", "diagonal of M with added mass: m11, m22, m33 (kg), m44, m55 (kg m^2)", 5),
    ("linear_damping", "X_u, Y_v, Z_w (kg/s), M_q, N_r (kg m^2/s)", 5),
    ("quadratic_damping", "X_u|u|, Y_v|v|, Z_w|w| (kg/m), M_q|q|, N_r|r| (kg m^2)", 5),
    ("weight", "weight W = m g (N)", 1),
    ("buoyancy", "buoyancy B (N); must equal weight", 1),
    ("bg", "metacentric height BG (m)", 1),
)


def vehicle_specs(prefix: str, v: VehicleParams, *, read_only: bool = True) -> list[Spec]:
    """Parameters of one vehicle model (Tables 1-2), under ``prefix`` (e.g. ``vehicle.``)."""
    out = []
    for field, desc, n in _VEHICLE:
        value = getattr(v, field)
        if n == 1:
            positive = field == "mass"
            out.append(
                Spec(
                    f"{prefix}{field}",
                    float(value),
                    desc,
                    lo=0.0,
                    hi=1e7,
                    positive=positive,
                    read_only=read_only,
                )
            )
        else:
            positive = field != "quadratic_damping"
            out.append(
                Spec(
                    f"{prefix}{field}",
                    [float(x) for x in value],
                    desc,
                    lo=0.0,
                    hi=1e7,
                    positive=positive,
                    length=5,
                    read_only=read_only,
                )
            )
    return out


def vehicle_from(values: dict[str, Any], prefix: str, name: str) -> VehicleParams:
    """Build VehicleParams from declared values (core validation errors name the ROS parameter)."""
    kw: dict[str, Any] = {
        field: (tuple(values[prefix + field]) if n == 5 else values[prefix + field])
        for field, _, n in _VEHICLE
    }
    try:
        return VehicleParams(name=name, **kw)
    except ConfigError as exc:
        raise ParameterError(_ros_key(exc.key, {f"{name}.": prefix}), exc.constraint) from None


def _ros_key(core_key: str, mapping: dict[str, str]) -> str:
    for core_prefix, ros_prefix in mapping.items():
        if core_key.startswith(core_prefix):
            return ros_prefix + core_key[len(core_prefix) :]
    return core_key


def _f5(v: Sequence[float]) -> list[float]:
    return [float(x) for x in v]


def timing_specs(sc: Scenario) -> list[Spec]:
    """``dt`` and ``plant_substeps`` (read-only: the graph's sampling)."""
    return [
        Spec(
            "dt",
            float(sc.dt),
            "controller sample period and zero-order-hold interval (s)",
            lo=1e-4,
            hi=0.1,
            read_only=True,
        ),
        Spec(
            "plant_substeps",
            int(sc.plant_substeps),
            "RK4 steps of each plant per sample (1)",
            lo=1,
            hi=1000,
            read_only=True,
        ),
    ]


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


LOCKSTEP_PUBLISH_EVERY = 20
"""The lockstep clock publishes every 20th sample (0.2 s of sim time at dt = 0.01 s).

Every node reads ``/clock``, so in lockstep each clock message costs a wake-up of every process at
the moment the loop needs the CPU. Measured on the 2-core machine (60-s mission, the loop from the
first to the last step): every sample 9.3-9.5x real time, every 4th 14x, every 10th 16-18x; the
CPU of the whole graph per step went from 2.1 ms to 1.35-1.5 ms. With the master publishing
ahead (2026-12-15, 200-s missions, three each): every 10th sample (window 20) 18.8-19.3x, every
20th (window 40) 18.5-21.1x. Simulators do the same: the ``publish_rate`` of gazebo_ros's /clock
is 10 Hz by default.
"""


def plant_specs(sc: Scenario, role: str) -> list[Spec]:
    """Parameters of the plant node for ``role`` (``master`` or ``slave``); defaults from ``sc``."""
    master = role == "master"
    v = sc.master if master else sc.slave
    eta0 = sc.eta0_master if master else sc.eta0_slave
    nu0 = sc.nu0_master if master else sc.nu0_slave
    return [
        *timing_specs(sc),
        *vehicle_specs("vehicle.", v),
        Spec(
            "initial_eta",
            _f5(eta0),
            "initial pose x, y, z (m, NED), theta, psi (rad)",
            lo=-1e6,
            hi=1e6,
            length=5,
            read_only=True,
        ),
        Spec(
            "initial_nu",
            _f5(nu0),
            "initial body velocity u, v, w (m/s), q, r (rad/s)",
            lo=-100.0,
            hi=100.0,
            length=5,
            read_only=True,
        ),
        Spec(
            "body_input",
            _f5(sc.master_input),
            "fixed body input X, Y, Z (N), M, N (N m) of the master (role master only)",
            lo=-1e6,
            hi=1e6,
            length=5,
            read_only=True,
        ),
        Spec(
            "wrench_limit",
            _f5(sc.wrench_limit),
            "largest |command| accepted per axis X, Y, Z (N), M, N "
            "(N m); a larger or non-finite command is refused and the last valid one held (role slave)",
            lo=0.0,
            hi=1e7,
            positive=True,
            length=5,
            read_only=True,
        ),
        Spec(
            "time_mode",
            "realtime",
            "lockstep: step from t_k to t_k+1 on the command stamped t_k and publish at once; "
            "realtime: publish t_k when the clock reaches it, holding the last command",
            choices=("lockstep", "realtime"),
            read_only=True,
        ),
        Spec(
            "duration",
            float(sc.duration),
            "lockstep: time of the last state published (s); 0 runs until stopped",
            lo=0.0,
            hi=1e7,
            read_only=True,
        ),
        Spec(
            "lockstep_window",
            LOCKSTEP_WINDOW,
            "lockstep: samples a published state may be ahead of /clock (1)",
            lo=1,
            hi=LOCKSTEP_WINDOW_MAX,
            read_only=True,
        ),
    ]


def controller_specs(sc: Scenario) -> list[Spec]:
    """Parameters of the controller node; defaults from ``sc``. Gains are tunable at runtime."""
    o, a = sc.osm_adp, sc.adp
    gain: dict[str, Any] = dict(lo=0.0, hi=1e6, positive=True, length=5)
    return [
        Spec(
            "controller",
            "osm_adp",
            "controller: osm_adp (OSM-ADP, Section 3.2) or adp (baseline, 3.1)",
            choices=("osm_adp", "adp"),
            read_only=True,
        ),
        *timing_specs(sc)[:1],
        *vehicle_specs("master.", sc.master),
        *vehicle_specs("slave.", sc.slave),
        Spec(
            "master_input",
            _f5(sc.master_input),
            "body input of AUV-M the model-based controller assumes X, Y, Z (N), M, N (N m)",
            lo=-1e6,
            hi=1e6,
            length=5,
            read_only=True,
        ),
        Spec(
            "wrench_limit",
            _f5(sc.wrench_limit),
            "clip of the published body wrench X, Y, Z (N), M, N (N m)",
            lo=0.0,
            hi=1e7,
            positive=True,
            length=5,
            read_only=True,
        ),
        Spec("osm_adp.K", _f5(o.K), "sliding-surface gain, s = K E1 + E2 (1/s)", **gain),
        Spec("osm_adp.Q1", _f5(o.Q1), "state weight of U = S'Q1 S + Phi(tau) (1)", **gain),
        Spec("osm_adp.R1", _f5(o.R1), "input weight of Phi(tau) (1)", **gain),
        Spec("osm_adp.gamma", _f5(o.gamma), "input bound |tau_i| < gamma_i (m/s^2; rad/s^2)", **gain),
        Spec("osm_adp.rho0", _f5(o.rho0), "initial performance bound rho(0) (m/s; rad/s)", **gain),
        Spec("osm_adp.rho_inf", _f5(o.rho_inf), "final performance bound, < rho0 (m/s; rad/s)", **gain),
        Spec("osm_adp.mu", _f5(o.mu), "convergence rate of rho(t) (1/s)", **gain),
        Spec("osm_adp.k1", float(o.k1), "learning rate of the weight law (1)", lo=0.0, hi=1e6),
        Spec(
            "osm_adp.W0", _f5(o.W0), "initial critic weights (1)", lo=-1e4, hi=1e4, length=5, read_only=True
        ),
        Spec(
            "osm_adp.sdot",
            o.sdot,
            "dS/dt form: paper (drops -M s rho_dot/rho) or exact",
            choices=("paper", "exact"),
        ),
        Spec(
            "osm_adp.weight_limit",
            float(o.weight_limit),
            "weights beyond +-limit are refused (1)",
            lo=1e-6,
            hi=1e12,
        ),
        Spec(
            "adp.Q",
            [float(x) for x in a.Q],
            "diagonal of Q in U = E'Q E + tau'R tau, E = [E1; E2] (1)",
            lo=0.0,
            hi=1e6,
            positive=True,
            length=10,
        ),
        Spec("adp.R", _f5(a.R), "diagonal of R (1)", **gain),
        Spec("adp.gamma", _f5(a.gamma), "hard saturation |tau_i| <= gamma_i (m/s^2; rad/s^2)", **gain),
        Spec("adp.k1", float(a.k1), "learning rate (1)", lo=0.0, hi=1e6),
        Spec(
            "adp.W0",
            [float(x) for x in a.W0],
            "initial critic weights (1)",
            lo=-1e4,
            hi=1e4,
            length=10,
            read_only=True,
        ),
        Spec(
            "adp.weight_limit",
            float(a.weight_limit),
            "weights beyond +-limit are refused (1)",
            lo=1e-6,
            hi=1e12,
        ),
        Spec(
            "state_timeout",
            0.05,
            "a state older than this (ROS time) stops the controller: zero wrench, "
            "adaptation frozen, ERROR on /diagnostics (s)",
            lo=1e-3,
            hi=10.0,
        ),
        Spec(
            "watchdog_rate",
            100.0,
            "rate of the staleness check on ROS time (Hz)",
            lo=1.0,
            hi=1000.0,
            read_only=True,
        ),
    ]


def monitor_specs(sc: Scenario) -> list[Spec]:
    """Parameters of the monitor node (its own copy of the surface and bound, for an independent check)."""
    o = sc.osm_adp
    gain: dict[str, Any] = dict(lo=0.0, hi=1e6, positive=True, length=5)
    return [
        Spec("osm_adp.K", _f5(o.K), "sliding-surface gain, s = K E1 + E2 (1/s)", **gain),
        Spec("osm_adp.rho0", _f5(o.rho0), "initial performance bound (m/s; rad/s)", **gain),
        Spec("osm_adp.rho_inf", _f5(o.rho_inf), "final performance bound, < rho0 (m/s; rad/s)", **gain),
        Spec("osm_adp.mu", _f5(o.mu), "convergence rate of rho(t) (1/s)", **gain),
        Spec(
            "wrench_limit",
            _f5(sc.wrench_limit),
            "actuator limit used to flag saturation X, Y, Z (N), M, N (N m)",
            lo=0.0,
            hi=1e7,
            positive=True,
            length=5,
        ),
        Spec("envelope_warn", 0.8, "WARN when max |s_i|/rho_i reaches this (1)", lo=0.0, hi=1.0),
        Spec(
            "state_timeout", 0.05, "an input older than this (ROS time) is stale: ERROR (s)", lo=1e-3, hi=10.0
        ),
        Spec("diagnostics_period", 1.0, "period of /diagnostics on ROS time (s)", lo=0.01, hi=60.0),
    ]


def clock_specs(sc: Scenario) -> list[Spec]:
    """Parameters of the clock node."""
    return [
        Spec(
            "mode",
            "realtime",
            "lockstep: t follows the loop (t_k once the monitor's /sync/progress reached t_k); "
            "realtime: t follows wall time x rtf",
            choices=("lockstep", "realtime"),
            read_only=True,
        ),
        Spec("dt", float(sc.dt), "step of the published time (s)", lo=1e-4, hi=0.1, read_only=True),
        Spec("rtf", 1.0, "real-time factor of realtime mode (1)", lo=0.01, hi=1000.0, read_only=True),
        Spec(
            "duration",
            float(sc.duration),
            "last time published (s); 0 runs until stopped",
            lo=0.0,
            hi=1e7,
            read_only=True,
        ),
        Spec(
            "paused",
            False,
            "hold the time; the launcher starts the clock paused and unpauses it once the graph is connected",
        ),
        Spec(
            "stall_timeout",
            0.0,
            "lockstep: exit 1 if no step completes for this long (wall s); 0 = wait forever",
            lo=0.0,
            hi=3600.0,
            read_only=True,
        ),
        Spec("exit_at_end", True, "exit 0 after publishing the last time", read_only=True),
        Spec(
            "lockstep_publish_every",
            LOCKSTEP_PUBLISH_EVERY,
            "lockstep: publish every n-th sample's time, and the last (1 = every sample); "
            "must be below the plants' lockstep_window",
            lo=1,
            hi=1000,
            read_only=True,
        ),
    ]


# ---------------------------------------------------------------------------------------------
# Declaring and reading.


def declare(node: Node, specs: Iterable[Spec]) -> dict[str, Any]:
    """Declare every spec on ``node`` and return the checked values (ParameterError on bad input)."""
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except InvalidParameterTypeException:
            kind = type(spec.default).__name__
            if isinstance(spec.default, list):
                kind = "list of doubles (write 1.0, not 1)"
            elif isinstance(spec.default, float):
                kind = "double (write 1.0, not 1)"
            raise ParameterError(spec.name, f"must be a {kind}") from None
        except InvalidParameterValueException:
            given = getattr(node, "_parameter_overrides", {}).get(spec.name)
            got = f", got {given.value}" if given is not None else ""
            raise ParameterError(spec.name, f"must be {spec.constraint()}{got}") from None
        values[spec.name] = spec.check(p.value)
    return values


def osm_adp_from(values: dict[str, Any], base: OsmAdpParams) -> OsmAdpParams:
    """OsmAdpParams from ``osm_adp.*`` values (missing keys keep ``base``)."""
    kw: dict[str, Any] = {}
    for f in ("K", "Q1", "R1", "gamma", "rho0", "rho_inf", "mu", "W0"):
        if f"osm_adp.{f}" in values:
            kw[f] = tuple(values[f"osm_adp.{f}"])
    for f in ("k1", "weight_limit", "sdot"):
        if f"osm_adp.{f}" in values:
            kw[f] = values[f"osm_adp.{f}"]
    try:
        return replace(base, **kw)
    except ConfigError as exc:
        raise ParameterError(exc.key, exc.constraint) from None


def adp_from(values: dict[str, Any], base: AdpParams) -> AdpParams:
    """AdpParams from ``adp.*`` values (missing keys keep ``base``)."""
    kw: dict[str, Any] = {}
    for f in ("Q", "R", "gamma", "W0"):
        if f"adp.{f}" in values:
            kw[f] = tuple(values[f"adp.{f}"])
    for f in ("k1", "weight_limit"):
        if f"adp.{f}" in values:
            kw[f] = values[f"adp.{f}"]
    try:
        return replace(base, **kw)
    except ConfigError as exc:
        raise ParameterError(exc.key, exc.constraint) from None


def controller_scenario(values: dict[str, Any]) -> Scenario:
    """The Scenario a controller node runs: models, input, limit and gains from its parameters."""
    base = Scenario()
    master = vehicle_from(values, "master.", "master")
    slave = vehicle_from(values, "slave.", "slave")
    try:
        sc = replace(
            base,
            master=master,
            slave=slave,
            master_input=tuple(values["master_input"]),
            wrench_limit=tuple(values["wrench_limit"]),
            dt=values["dt"],
            duration=values["dt"],  # the controller never ends by itself; any whole multiple of dt
        )
    except ConfigError as exc:
        raise ParameterError(exc.key, exc.constraint) from None
    return replace(sc, osm_adp=osm_adp_from(values, base.osm_adp), adp=adp_from(values, base.adp))


# ---------------------------------------------------------------------------------------------
# Parameter files (the launcher's generated YAML and config/*.yaml).


def scenario_values(sc: Scenario, node: str, *, role: str = "master") -> dict[str, Any]:
    """Parameter values of ``node`` (plant, controller, monitor or clock) for scenario ``sc``."""
    if node == "plant":
        specs = plant_specs(sc, role)
        vals: dict[str, Any] = {"role": role}
    elif node == "controller":
        specs = controller_specs(sc)
        vals = {}
    elif node == "monitor":
        specs = monitor_specs(sc)
        vals = {}
    elif node == "clock":
        specs = clock_specs(sc)
        vals = {}
    else:
        raise ValueError(f"unknown node {node!r}")
    for s in specs:
        vals[s.name] = s.default
    return vals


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


def params_document(values: dict[str, Any], use_sim_time: bool = True) -> dict[str, Any]:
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
        "# Generated by auv_sync_ros.ros.params.params_file_text; test_nodes_params checks it is current.\n"
    )
    doc = params_document(values, use_sim_time=node != "clock")
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
