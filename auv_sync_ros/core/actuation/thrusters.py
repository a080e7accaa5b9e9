"""Thruster layouts of AUV-S: value objects, the thrust-allocation matrix B and its checks.

A layout is a list of thrusters, each a point force ``f d`` at ``r`` in the body frame (FRD,
metres from the body origin of :mod:`auv_sync_ros.core.vehicle`), with asymmetric limits
``f_min < 0 < f_max`` (N), a first-order time constant and an optional deadband. The body
wrench of the 5-DOF model (DOF order x, y, z, theta, psi; rows X, Y, Z, M, N) produced by the
thrusts ``f`` (n,) is ``B f`` with column i of B

    ``B[:, i] = (d_x, d_y, d_z, (r x d)_y, (r x d)_z)``
    ``        = (d_x, d_y, d_z, r_z d_x - r_x d_z, r_x d_y - r_y d_x)``

(roll is not a DOF of the model, so ``(r x d)_x`` is dropped). The layout files are
``config/thrusters/*.yaml`` (docs/thrusters.md); this module builds a layout from the parsed
mapping, so the core stays free of YAML.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auv_sync_ros.core.schema import param, validate
from auv_sync_ros.errors import ConfigError

Vec3 = tuple[float, float, float]

DOF_ROWS = ("X", "Y", "Z", "M", "N")
"""Rows of B: the body wrench of the 5-DOF model (N, N, N, N m, N m)."""

MAX_THRUSTERS = 16

FAILURE_MODES = ("zero", "stuck")

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Thruster:
    """One thruster: where it pushes, which way, how hard and how fast.

    ``min_thrust < 0 < max_thrust``: zero thrust is inside the limits, so a layout whose B has
    rank 5 can produce every small wrench in every direction (the rank check is then the test
    of a spanning layout).
    """

    name: str = param("t", "label of the thruster (topic and figure legends)")
    position: Vec3 = param((0.0, 0.0, 0.0), "point of application r in the body frame (FRD)",
                           unit="m, m, m", lo=-100.0, hi=100.0)  # fmt: skip
    direction: Vec3 = param((1.0, 0.0, 0.0), "direction d of positive thrust (body frame FRD; normalised)",
                            unit="1, 1, 1", lo=-1e3, hi=1e3)  # fmt: skip
    min_thrust: float = param(
        -100.0, "most negative (reverse) thrust", unit="N", lo=-1e6, hi=0.0, hi_open=True
    )
    max_thrust: float = param(100.0, "largest forward thrust", unit="N", lo=0.0, lo_open=True, hi=1e6)
    time_constant: float = param(0.0, "first-order time constant of the thrust (0: instantaneous)",
                                 unit="s", lo=0.0, hi=10.0)  # fmt: skip
    deadband: float = param(0.0, "commands with |f| below it produce no thrust", unit="N", lo=0.0)

    def __post_init__(self) -> None:
        validate(self, f"{self.name}.")
        if not _NAME.fullmatch(self.name):
            raise ConfigError(f"{self.name}.name", "must be letters, digits and _, not starting with a digit "
                                                   "(it names the thruster's ROS topic)")  # fmt: skip
        n = math.sqrt(sum(c * c for c in self.direction))
        if n < 1e-9:
            raise ConfigError(f"{self.name}.direction", "must not be the zero vector")
        object.__setattr__(self, "direction", tuple(c / n for c in self.direction))
        if self.deadband >= min(-self.min_thrust, self.max_thrust):
            raise ConfigError(
                f"{self.name}.deadband", f"must be < min(-min_thrust, max_thrust), got {self.deadband}"
            )

    @property
    def column(self) -> tuple[float, float, float, float, float]:
        """Its column of B: ``(d, (r x d)_y, (r x d)_z)``."""
        (rx, ry, rz), (dx, dy, dz) = self.position, self.direction
        return (dx, dy, dz, rz * dx - rx * dz, rx * dy - ry * dx)


@dataclass(frozen=True)
class ThrusterLayout:
    """A vehicle's thrusters; ``B`` (5, n) maps their thrusts to the body wrench.

    Raises
    ------
    ConfigError
        If there are no thrusters, names repeat, or B does not span the 5 controlled DOF
        (rank < 5): some wrench directions could then not be produced at all.
    """

    name: str
    thrusters: tuple[Thruster, ...]
    B: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        key = f"{self.name}: thrusters"
        if not 1 <= len(self.thrusters) <= MAX_THRUSTERS:
            raise ConfigError(key, f"must list 1 to {MAX_THRUSTERS} thrusters, got {len(self.thrusters)}")
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ConfigError(key, f"names must be unique, got {', '.join(names)}")
        b = np.array([t.column for t in self.thrusters], dtype=float).T
        b.setflags(write=False)
        object.__setattr__(self, "B", b)
        rank = int(np.linalg.matrix_rank(b, tol=1e-9 * max(1.0, float(np.abs(b).max()))))
        if rank < len(DOF_ROWS):
            raise ConfigError(key, f"B has rank {rank}: the thrusters do not span the 5 controlled DOF "
                                   f"(X, Y, Z, M, N) and some wrenches could never be produced")  # fmt: skip

    @property
    def n(self) -> int:
        return len(self.thrusters)

    @property
    def f_min(self) -> np.ndarray:
        return np.array([t.min_thrust for t in self.thrusters])

    @property
    def f_max(self) -> np.ndarray:
        return np.array([t.max_thrust for t in self.thrusters])

    def check_failures(self, failures: Sequence[Failure], key: str = "thrusters.failures") -> None:
        """ConfigError if a failure names no thruster of this layout or sticks outside its limits."""
        for i, fl in enumerate(failures):
            if fl.index >= self.n:
                raise ConfigError(f"{key}[{i}].index", f"must be < {self.n} (layout {self.name} has "
                                                       f"{self.n} thrusters), got {fl.index}")  # fmt: skip
            t = self.thrusters[fl.index]
            if not t.min_thrust <= fl.value <= t.max_thrust:
                raise ConfigError(f"{key}[{i}].value", f"must be in [{t.min_thrust:g}, {t.max_thrust:g}] "
                                                       f"(thruster {t.name}), got {fl.value:g}")  # fmt: skip


@dataclass(frozen=True)
class Failure:
    """A thruster failing at ``time``: its output is ``0`` (``zero``) or held at ``value`` (``stuck``)."""

    index: int
    time: float
    mode: str = "zero"
    value: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, int) or self.index < 0:
            raise ConfigError("index", f"must be an integer >= 0, got {self.index!r}")
        if self.mode not in FAILURE_MODES:
            raise ConfigError("mode", f"must be one of {', '.join(FAILURE_MODES)}, got {self.mode!r}")
        for k in ("time", "value"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(k, f"must be a finite number, got {v!r}")
            object.__setattr__(self, k, float(v))
        if self.time < 0.0:
            raise ConfigError("time", f"must be >= 0, got {self.time:g}")
        if self.mode == "zero" and self.value != 0.0:
            raise ConfigError("value", "must be 0 (or left out) for mode zero")

    def text(self) -> str:
        """The canonical text form ``index@time:mode[=value]`` (:func:`parse_failures` reads it)."""
        return f"{self.index}@{self.time:g}:{self.mode}" + (
            f"={self.value:g}" if self.mode == "stuck" else ""
        )


def parse_failures(value: Any, key: str = "thrusters.failures") -> tuple[Failure, ...]:
    """Failures from a list of mappings ``{index, time, mode, value}`` (the scenario file) or the
    text ``"index@time:mode[=value]; ..."`` (a ROS string parameter, ``--set``); sorted by time.

    Raises
    ------
    ConfigError
        Naming ``key[i].<field>`` and what it must be.
    """
    items: list[Failure] = []
    if isinstance(value, str):
        for i, part in enumerate(p.strip() for p in value.split(";")):
            if not part:
                continue
            try:
                idx, rest = part.split("@", 1)
                when, _, mode = rest.partition(":")
                mode, _, val = (mode or "zero").partition("=")
                entry: dict[str, Any] = {"index": int(idx), "time": float(when), "mode": mode.strip()}
                if val:
                    entry["value"] = float(val)
            except ValueError:
                raise ConfigError(
                    f"{key}[{i}]", f"must look like INDEX@TIME:zero or INDEX@TIME:stuck=VALUE, got {part!r}"
                ) from None
            items.append(_failure(entry, f"{key}[{i}]"))
    elif isinstance(value, Sequence) and not isinstance(value, bytes):
        for i, entry in enumerate(value):
            if isinstance(entry, Failure):
                items.append(entry)
            elif isinstance(entry, Mapping):
                items.append(_failure(entry, f"{key}[{i}]"))
            else:
                raise ConfigError(
                    f"{key}[{i}]", f"must be a mapping {{index, time, mode, value}}, got {entry!r}"
                )
    else:
        raise ConfigError(key, f"must be a list of {{index, time, mode, value}} or a string, got {value!r}")
    seen: set[int] = set()
    for i, fl in enumerate(items):
        if fl.index in seen:
            raise ConfigError(f"{key}[{i}].index", f"thruster {fl.index} fails twice")
        seen.add(fl.index)
    return tuple(sorted(items, key=lambda f: (f.time, f.index)))


def parse_runtime_failures(
    layout: ThrusterLayout, out_of_service: str = "", stuck: str = ""
) -> dict[int, float]:
    """The thrusters failed at runtime, ``{index: thrust it is held at}``, as
    :meth:`~auv_sync_ros.core.actuation.allocation.Allocator.plan` takes them.

    ``out_of_service``: ``"1, tunnel_bow"`` -- thrusters (index or name) switched off (0 N);
    ``stuck``: ``"4:10, stern_port:-5.5"`` -- thrusters (index or name) stuck at a thrust (N) inside
    their limits. A thruster may appear once in all.

    Raises
    ------
    ConfigError
        Naming ``out_of_service`` or ``stuck`` and the offending entry.
    """
    names = {t.name: i for i, t in enumerate(layout.thrusters)}
    out: dict[int, float] = {}

    def thruster(key: str, token: str) -> int:
        i = names.get(token, int(token) if token.isdigit() else -1)
        if not 0 <= i < layout.n:
            raise ConfigError(key, f"{token!r} is not a thruster of layout {layout.name} (indices "
                                   f"0..{layout.n - 1} or names {', '.join(names)})")  # fmt: skip
        if i in out:
            raise ConfigError(key, f"thruster {token!r} is failed twice (out_of_service and stuck "
                                   "name each thruster at most once)")  # fmt: skip
        return i

    for part in (p.strip() for p in out_of_service.split(",")):
        if part:
            out[thruster("out_of_service", part)] = 0.0
    for part in (p.strip() for p in stuck.split(",")):
        if not part:
            continue
        token, sep, val = (x.strip() for x in part.partition(":"))
        try:
            value = float(val) if sep else math.nan
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ConfigError("stuck", f"must be THRUSTER:THRUST_N, ... (THRUSTER an index or a name, THRUST "
                                       f"a finite number), got {part!r}")  # fmt: skip
        i = thruster("stuck", token)
        t = layout.thrusters[i]
        if not t.min_thrust <= value <= t.max_thrust:
            raise ConfigError("stuck", f"{part!r}: thrust must be in [{t.min_thrust:g}, {t.max_thrust:g}] N "
                                       f"(thruster {t.name})")  # fmt: skip
        out[i] = value
    return out


def _failure(entry: Mapping[str, Any], key: str) -> Failure:
    unknown = set(entry) - {"index", "time", "mode", "value"}
    if unknown:
        raise ConfigError(f"{key}.{sorted(unknown)[0]}", "unknown key (known: index, time, mode, value)")
    for k in ("index", "time"):
        if k not in entry:
            raise ConfigError(f"{key}.{k}", "is required")
    try:
        return Failure(**dict(entry))
    except ConfigError as exc:
        raise ConfigError(f"{key}.{exc.key}", exc.constraint) from None


def layout_from_mapping(data: Any, name: str, source: str = "") -> ThrusterLayout:
    """The layout of a parsed layout file: ``{thrusters: [{name, position, direction, min_thrust,
    max_thrust, time_constant, deadband}, ...]}``, called ``name``; ``source`` (default ``name``:
    the file) prefixes every message.

    Raises
    ------
    ConfigError
        Naming ``<name>: <thruster>.<key>`` and its constraint.
    """
    src = source or name
    if not isinstance(data, Mapping) or set(data) - {"thrusters", "description"}:
        extra = sorted(set(data) - {"thrusters", "description"}) if isinstance(data, Mapping) else []
        what = f"unknown key {extra[0]!r}" if extra else "must be a mapping with a list 'thrusters'"
        raise ConfigError(src, f"{what} (known: thrusters, description)")
    entries = data.get("thrusters")
    if not isinstance(entries, list):
        raise ConfigError(f"{src}: thrusters", "must be a list of thrusters")
    known = [f.name for f in Thruster.__dataclass_fields__.values()]
    out = []
    for i, e in enumerate(entries):
        if not isinstance(e, Mapping):
            raise ConfigError(f"{src}: thrusters[{i}]", "must be a mapping of thruster keys")
        kw = {"name": f"t{i}", **e}
        unknown = sorted(set(kw) - set(known))
        if unknown:
            raise ConfigError(
                f"{src}: thrusters[{i}].{unknown[0]}", f"unknown key (known: {', '.join(known)})"
            )
        try:
            out.append(Thruster(**kw))
        except ConfigError as exc:
            raise ConfigError(f"{src}: {exc.key}", exc.constraint) from None
        except TypeError as exc:
            raise ConfigError(f"{src}: thrusters[{i}]", str(exc)) from None
    try:
        return ThrusterLayout(name, tuple(out))
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc.key}" if source else exc.key, exc.constraint) from None


@dataclass(frozen=True)
class Thrusters:
    """AUV-S's actuation: ``layout: none`` applies the controller's body wrench as is (the paper);
    a layout allocates it to bounded thrusters with their dynamics and failures (docs/thrusters.md).

    ``spec`` is the layout that ``layout`` names, resolved by ``auv_sync_ros.config`` from
    ``config/thrusters/NAME.yaml`` or a file (the core reads no YAML); a Python user may pass a
    :class:`ThrusterLayout` directly.
    """

    layout: str = param("none", "thruster layout of AUV-S: none (the body wrench is applied as is), the "
                        "name of one in config/thrusters/, or a layout YAML file",
                        read_only=True)  # fmt: skip
    allocation: str = param("constrained", "allocation method: pinv (pseudo-inverse, then clamp) or "
                            "constrained (weighted least squares in the limits, then least thrust)",
                            choices=("pinv", "constrained"), read_only=True)  # fmt: skip
    weight: tuple[float, float, float, float, float] = param(
        (1.0, 1.0, 1.0, 10.0, 10.0), "weight W of each wrench component's error when the demand is "
        "unattainable (constrained; M and N first: attitude priority)",
        unit="1/N, 1/N, 1/N, 1/(N m), 1/(N m)",
        lo=0.0, lo_open=True, hi=1e6, read_only=True,
    )  # fmt: skip
    failures: str = param("", "thruster failures: a list of {index, time, mode: zero|stuck, value} in a "
                          "file, or 'INDEX@TIME:zero; INDEX@TIME:stuck=VALUE'", read_only=True)  # fmt: skip
    spec: ThrusterLayout | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        # A list of mappings (scenario file) becomes the canonical text, the form a ROS string
        # parameter and --set carry.
        if not isinstance(self.failures, str):
            fl = parse_failures(self.failures)
            object.__setattr__(self, "failures", "; ".join(f.text() for f in fl))
        validate(self, "thrusters.")
        fl = parse_failures(self.failures)
        if self.spec is not None:
            self.spec.check_failures(fl)

    @property
    def on(self) -> bool:
        return self.layout != "none"

    @property
    def failure_list(self) -> tuple[Failure, ...]:
        return parse_failures(self.failures)

    def resolved(self) -> ThrusterLayout:
        """The layout; ConfigError if ``layout`` names one that was not loaded."""
        if self.spec is None:
            raise ConfigError("thrusters.layout", f"layout {self.layout!r} is not loaded (load the scenario "
                              "with auv_sync_ros.config, or pass Thrusters(spec=...))")  # fmt: skip
        return self.spec
