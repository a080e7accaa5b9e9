"""Scenario files: YAML <-> :class:`~auv_sync_ros.core.Scenario`, with ``KEY=VALUE`` overrides.

A scenario file is a YAML mapping with the groups and keys of ``config/paper_scenario.yaml``;
any key left out keeps the paper's value. Every problem (bad YAML, unknown key, wrong type or
length, a violated constraint) raises :class:`~auv_sync_ros.errors.ConfigError` naming the dotted
key, before anything runs or is written.

Per-DOF lists take 5 numbers in DOF order (x, y, z, theta, psi); a single number stands for the
same value on every element (``--set osm_adp.rho_inf=0.15``). ``KEY[i]=VALUE`` sets one element.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

import yaml

from auv_sync_ros.core.controllers import AdpParams, OsmAdpParams
from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.core.vehicle import VehicleParams
from auv_sync_ros.errors import ConfigError

_VEHICLE_KEYS = ("mass", "inertia", "linear_damping", "quadratic_damping", "weight", "buoyancy", "bg")
_TOP_KEYS = ("duration", "dt", "plant_substeps", "wrench_limit")


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The nested mapping of ``sc`` in the scenario-file layout (lists, floats, ints, strings)."""

    def vehicle(v: VehicleParams, eta0: Iterable[float], nu0: Iterable[float]) -> dict[str, Any]:
        d: dict[str, Any] = {k: _plain(getattr(v, k)) for k in _VEHICLE_KEYS}
        d["eta0"] = list(eta0)
        d["nu0"] = list(nu0)
        return d

    out: dict[str, Any] = {k: _plain(getattr(sc, k)) for k in _TOP_KEYS}
    out["master"] = vehicle(sc.master, sc.eta0_master, sc.nu0_master)
    out["master"]["input"] = list(sc.master_input)
    out["slave"] = vehicle(sc.slave, sc.eta0_slave, sc.nu0_slave)
    out["osm_adp"] = {f.name: _plain(getattr(sc.osm_adp, f.name)) for f in fields(OsmAdpParams)}
    out["adp"] = {f.name: _plain(getattr(sc.adp, f.name)) for f in fields(AdpParams)}
    return out


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build a Scenario from a (possibly partial) mapping in the scenario-file layout."""
    merged = scenario_to_dict(Scenario())
    _merge(merged, data, "")
    m, s = merged["master"], merged["slave"]
    return Scenario(
        master=VehicleParams(name="master", **{k: m[k] for k in _VEHICLE_KEYS}),
        slave=VehicleParams(name="slave", **{k: s[k] for k in _VEHICLE_KEYS}),
        master_input=m["input"],
        eta0_master=m["eta0"],
        nu0_master=m["nu0"],
        eta0_slave=s["eta0"],
        nu0_slave=s["nu0"],
        osm_adp=OsmAdpParams(**merged["osm_adp"]),
        adp=AdpParams(**merged["adp"]),
        **{k: merged[k] for k in _TOP_KEYS},
    )


def _merge(into: dict[str, Any], data: Mapping[str, Any], prefix: str) -> None:
    if not isinstance(data, Mapping):
        raise ConfigError(prefix.rstrip(".") or "<file>", "must be a mapping of keys to values")
    for key, value in data.items():
        path = f"{prefix}{key}"
        if not isinstance(key, str) or key not in into:
            known = ", ".join(sorted(into))
            raise ConfigError(path, f"unknown key (known here: {known})")
        into[key] = _coerce(path, into[key], value)


def _coerce(path: str, default: Any, value: Any) -> Any:
    """Check ``value`` against the type of ``default`` and return it in that type."""
    if isinstance(default, dict):
        merged = copy.deepcopy(default)
        _merge(merged, value, f"{path}.")
        return merged
    if isinstance(default, list):
        n = len(default)
        if _is_number(value):
            return [float(value)] * n
        if not isinstance(value, list):
            raise ConfigError(path, f"must be a list of {n} numbers, got {type(value).__name__}")
        if len(value) != n:
            raise ConfigError(path, f"must have {n} elements, got {len(value)}")
        for i, v in enumerate(value):
            if not _is_number(v):
                raise ConfigError(f"{path}[{i}]", f"must be a number, got {v!r}")
        return [float(v) for v in value]
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(path, f"must be true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, f"must be an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if not _is_number(value):
            raise ConfigError(path, f"must be a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(path, f"must be finite, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(path, f"must be a string, got {value!r}")
        return value
    raise ConfigError(path, "cannot be set")  # pragma: no cover - every default has one of the types above


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_OVERRIDE = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_.]*?)(?:\[(?P<index>\d+)\])?=(?P<value>.*)$", re.DOTALL)


def apply_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` strings (YAML-parsed values, ``KEY[i]=VALUE`` for one element) to ``data``."""
    out = copy.deepcopy(data)
    for item in overrides:
        m = _OVERRIDE.match(item)
        if not m:
            raise ConfigError(item, "override must look like KEY=VALUE, e.g. osm_adp.rho_inf=0.15")
        key, index = m["key"], m["index"]
        try:
            value = yaml.safe_load(m["value"])
        except yaml.YAMLError:
            raise ConfigError(key, f"value {m['value']!r} is not valid YAML") from None
        parts = key.split(".")
        node: dict[str, Any] = out
        for depth, part in enumerate(parts[:-1]):
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ConfigError(".".join(parts[: depth + 1]), "is not a group of keys")
            node = nxt
        last = parts[-1]
        if index is not None:
            base = scenario_to_dict(Scenario())
            for part in parts:
                if not isinstance(base, dict) or part not in base:
                    raise ConfigError(key, "unknown key")
                base = base[part]
            if not isinstance(base, list):
                raise ConfigError(key, "is not a list; drop the [index]")
            current = node.get(last, base)
            current = list(current) if isinstance(current, list) else [current] * len(base)
            i = int(index)
            if i >= len(current):
                raise ConfigError(f"{key}[{i}]", f"index out of range (the list has {len(current)} elements)")
            current[i] = value
            node[last] = current
        else:
            node[last] = value
    return out


def read_scenario_file(path: str | Path) -> dict[str, Any]:
    """The raw mapping of a scenario YAML file (empty file -> empty mapping)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(p), f"cannot read the scenario file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(str(p), f"invalid YAML{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(str(p), "must be a YAML mapping of keys to values")
    return data


def load_scenario(path: str | Path | None = None, overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario file (the paper's scenario if ``path`` is None) and apply overrides.

    Raises
    ------
    ConfigError
        Naming the offending key and its constraint.
    """
    data = read_scenario_file(path) if path is not None else {}
    return scenario_from_dict(apply_overrides(data, overrides))


def dump_scenario(sc: Scenario) -> str:
    """YAML text of ``sc`` that :func:`load_scenario` reads back to an equal Scenario."""
    return yaml.safe_dump(scenario_to_dict(sc), sort_keys=False, default_flow_style=None)
