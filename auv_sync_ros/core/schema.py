"""The one parameter schema: each parameter is declared once, on the field of its value object.

A parameter is a field of a frozen dataclass (a *value object*: :class:`VehicleParams`,
:class:`OsmAdpParams`, :class:`Scenario`, a node's settings) declared with :func:`param`::

    k1: float = param(0.5, "learning rate of the weight law, Eq. (31)", unit="1", lo=0.0, hi=1e6)

The :class:`Param` stored in the field's metadata holds everything about it but its name and its
default (the field's own): type and shape, unit, range, choices, description, read-only. From
these declarations alone come

* the value object's own validation (:func:`validate`, called from its ``__post_init__``),
* the scenario file and ``--set KEY=VALUE`` (``config.py`` walks :func:`leaves` of ``Scenario``),
* the ROS 2 parameters, their ``ParameterDescriptor``\\ s and the shipped parameter files
  (``ros/params.py``, which selects schema paths per node),
* the parameter tables of ``docs/parameters.md``.

:meth:`Param.check` is the only check of a single value: whichever boundary a value crosses
(a file, ``--set``, a ROS parameter at startup or at runtime, a Python constructor), the same
mistake gives the same one-line message, e.g. ``osm_adp.k1: must be in [0, 1e+06], got -1.0``.
Rules between fields (``rho_inf < rho0``, ``buoyancy == weight``, ...) are written once, in
the value object's ``__post_init__`` after :func:`validate`.

The schema is deliberately stdlib-only (no rclpy, no yaml): the core stays ROS-free, and each
boundary turns a :class:`Leaf` into its own form (a YAML key, a ROS parameter).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

from auv_sync_ros.errors import ConfigError

Kind = Literal["float", "int", "bool", "str", "vector"]

_META = "param"


@dataclass(frozen=True)
class Param:
    """How one parameter looks and what it must satisfy (its name and default are its field's).

    Attributes
    ----------
    kind : {"float", "int", "bool", "str", "vector"}
        ``vector`` is a fixed-length list of floats (per-DOF values in DOF order x, y, z,
        theta, psi when ``length`` is 5).
    description : str
        What it is, one line, without the unit.
    unit : str
        SI unit (``1`` for dimensionless; per element for vectors, e.g. ``m, m, m, rad, rad``).
    length : int
        Number of elements of a vector (0 for scalars).
    lo, hi : float, optional
        Bounds of a number, or of every element of a vector.
    lo_open, hi_open : bool
        The bound itself is excluded (``> 0`` rather than ``>= 0``).
    choices : tuple of str
        Allowed values of a string.
    read_only : bool
        Fixed for the life of a node: a runtime ``set_parameters`` is refused.
    key : str
        The name in the scenario file when it differs from the attribute (``master.eta0`` for
        ``Scenario.eta0_master``); also the name error messages use.
    """

    kind: Kind
    description: str
    unit: str = ""
    length: int = 0
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    key: str = ""

    # -- describing -----------------------------------------------------------------------------

    def range_text(self) -> str:
        """The bounds as text (``in [0, 1e+06]``, ``> 0``), empty if unbounded."""
        if self.lo is not None and self.hi is not None:
            return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {self.lo:g}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {self.hi:g}"
        return ""

    def type_text(self) -> str:
        """Type and shape as text (``float``, ``5 floats``)."""
        return f"{self.length} floats" if self.kind == "vector" else self.kind

    def constraint(self) -> str:
        """Everything a value must satisfy beyond its type, as text (docs, descriptors)."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind == "bool":
            return "true or false"
        rng = self.range_text()
        if self.kind == "vector":
            return f"{self.length} elements" + (f", each {rng}" if rng else "")
        return rng or "any"

    # -- checking -------------------------------------------------------------------------------

    def check(self, key: str, value: Any) -> Any:
        """``value`` in this parameter's type (float, int, bool, str, tuple of floats).

        Raises
        ------
        ConfigError
            Naming ``key`` (``key[i]`` for one element) and what the value must satisfy.
        """
        if self.kind == "float":
            return self._number(key, value)
        if self.kind == "vector":
            if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
                raise ConfigError(key, f"must be a list of {self.length} numbers, got {_type(value)}")
            items = list(value)
            if len(items) != self.length:
                raise ConfigError(key, f"must have {self.length} elements, got {len(items)}")
            return tuple(self._number(f"{key}[{i}]", v) for i, v in enumerate(items))
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(key, f"must be an integer, got {value!r}")
            self._bounds(key, value)
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(key, f"must be true or false, got {value!r}")
            return value
        if not isinstance(value, str):
            raise ConfigError(key, f"must be a string, got {value!r}")
        if self.choices and value not in self.choices:
            raise ConfigError(key, f"must be one of {', '.join(self.choices)}, got {value!r}")
        return value

    def _number(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"must be a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(key, f"must be finite, got {v}")
        self._bounds(key, v)
        return v

    def _bounds(self, key: str, v: float) -> None:
        lo, hi = self.lo, self.hi
        below = lo is not None and (v <= lo if self.lo_open else v < lo)
        above = hi is not None and (v >= hi if self.hi_open else v > hi)
        if below or above:
            raise ConfigError(key, f"must be {self.range_text()}, got {v!r}")


def param(default: Any, description: str, **kw: Any) -> Any:
    """A dataclass field declaring a parameter: ``default``, and a :class:`Param` from ``kw``.

    ``kind`` is taken from the default unless given (a tuple is a vector of its length).
    """
    if "kind" not in kw:
        if isinstance(default, bool):
            kw["kind"] = "bool"
        elif isinstance(default, int):
            kw["kind"] = "int"
        elif isinstance(default, float):
            kw["kind"] = "float"
        elif isinstance(default, str):
            kw["kind"] = "str"
        else:
            kw["kind"] = "vector"
            kw.setdefault("length", len(default))
    return dataclasses.field(default=default, metadata={_META: Param(description=description, **kw)})


def param_of(f: dataclasses.Field[Any]) -> Param | None:
    """The :class:`Param` declared on a dataclass field, if it is a parameter."""
    p = f.metadata.get(_META)
    return p if isinstance(p, Param) else None


def validate(obj: Any, prefix: str = "") -> None:
    """Check and normalise every parameter field of the frozen dataclass ``obj`` in place.

    Error messages name ``prefix + name`` (or ``prefix + Param.key``). Called first thing in the
    value objects' ``__post_init__``; their cross-field rules follow it.
    """
    for f in dataclasses.fields(obj):
        p = param_of(f)
        if p is not None:
            object.__setattr__(obj, f.name, p.check(prefix + (p.key or f.name), getattr(obj, f.name)))


@dataclass(frozen=True)
class Leaf:
    """One parameter of a schema tree, as a boundary sees it.

    Attributes
    ----------
    path : str
        Dotted name in the scenario file and in messages (``osm_adp.k1``, ``master.eta0``).
    attrs : tuple of str
        Attribute path from the root value object (``("osm_adp", "k1")``, ``("eta0_master",)``).
    param : Param
        The declaration.
    default : Any
        The value in the root's defaults.
    """

    path: str
    attrs: tuple[str, ...]
    param: Param
    default: Any

    def get(self, root: Any) -> Any:
        """This parameter's value in the value object ``root``."""
        for a in self.attrs:
            root = getattr(root, a)
        return root


def _field_default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def leaves(root: Any, prefix: str = "") -> Iterator[Leaf]:
    """Every parameter of the value object (or dataclass type) ``root``, nested groups included.

    A field whose default is itself a dataclass with parameters (``Scenario.master``) is a group:
    its parameters appear as ``<field>.<name>``. Order: declaration order.
    """
    obj = root if not isinstance(root, type) else None
    for f in dataclasses.fields(root):
        value = getattr(obj, f.name) if obj is not None else _field_default(f)
        p = param_of(f)
        if p is not None:
            path = prefix + (p.key or f.name)
            yield Leaf(path, (f.name,), p, value)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            for leaf in leaves(value, f"{prefix}{f.name}."):
                yield Leaf(leaf.path, (f.name, *leaf.attrs), leaf.param, leaf.default)


def build(cls: type[Any], values: Mapping[tuple[str, ...], Any], base: Any | None = None) -> Any:
    """An instance of the dataclass ``cls`` from values by attribute path (missing ones from ``base``).

    Nested groups are built the same way, from the group's current value object (which keeps its
    label, e.g. the ``name`` of a :class:`VehicleParams` that prefixes its messages). Validation
    is the constructors' (:func:`validate` and the cross-field rules), done once.
    """
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        current = getattr(base, f.name) if base is not None else _field_default(f)
        sub = {k[1:]: v for k, v in values.items() if len(k) > 1 and k[0] == f.name}
        if (f.name,) in values:
            kw[f.name] = values[(f.name,)]
        elif sub and dataclasses.is_dataclass(current) and not isinstance(current, type):
            kw[f.name] = build(type(current), sub, current)
        elif current is not dataclasses.MISSING:
            kw[f.name] = current
    return cls(**kw)


def _type(value: Any) -> str:
    return type(value).__name__
