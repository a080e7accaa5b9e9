"""Scenario files: YAML <-> :class:`~auv_sync_ros.core.Scenario`, with ``KEY=VALUE`` overrides.

The scenario file's keys are the parameters of the ``Scenario`` schema (``core/schema.py``): this
module walks it and keeps no key list of its own. A file is a YAML mapping of those keys, grouped
as in ``config/paper_scenario.yaml`` (``master.mass`` is ``mass`` under ``master:``); any key left
out keeps the paper's value. Every problem (bad YAML, unknown key, wrong type or length, a
violated constraint) raises :class:`~auv_sync_ros.errors.ConfigError` naming the dotted key, before
anything runs or is written; the messages are the schema's (``docs/parameters.md``).

Per-DOF lists take 5 numbers in DOF order (x, y, z, theta, psi); a single number stands for the
same value on every element (``--set osm_adp.rho_inf=0.15``). ``KEY[i]=VALUE`` sets one element.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from auv_sync_ros.core.actuation.thrusters import ThrusterLayout, layout_from_mapping
from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.core.schema import Leaf, build, leaves
from auv_sync_ros.errors import ConfigError

LEAVES: dict[str, Leaf] = {leaf.path: leaf for leaf in leaves(Scenario)}
"""Every key of the scenario file, by dotted path."""

# Every group and sub-group (``waves`` and ``waves.slave`` for ``waves.slave.amplitude``).
_GROUPS = {path.rsplit(".", n)[0] for path in LEAVES for n in range(1, path.count(".") + 1)}


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The nested mapping of ``sc`` in the scenario-file layout (lists, floats, ints, strings)."""
    top: dict[str, Any] = {}
    groups: dict[str, Any] = {}
    for path, leaf in LEAVES.items():
        value = leaf.get(sc)
        value = list(value) if isinstance(value, tuple) else value
        if "." in path:
            first, *inner, key = path.split(".")
            node = groups.setdefault(first, {})
            for part in inner:
                node = node.setdefault(part, {})
            node[key] = value
        else:
            top[path] = value
    return {**top, **groups}


def scenario_from_dict(data: Mapping[str, Any], overrides: Iterable[str] = ()) -> Scenario:
    """Build a Scenario from a (possibly partial) mapping in the scenario-file layout, then overrides."""
    flat: dict[str, Any] = {}
    _walk(data, "", flat)
    for item in overrides:
        _override(flat, item)
    return resolve_thrusters(build(Scenario, {LEAVES[path].attrs: value for path, value in flat.items()}))


def _walk(data: Any, prefix: str, flat: dict[str, Any]) -> None:
    if not isinstance(data, Mapping):
        raise ConfigError(prefix.rstrip(".") or "<file>", "must be a mapping of keys to values")
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(key, str) and path in LEAVES:
            flat[path] = _broadcast(LEAVES[path], value)
        elif isinstance(key, str) and path in _GROUPS:
            _walk(value, f"{path}.", flat)
        else:
            known = sorted({p[len(prefix) :].split(".")[0] for p in LEAVES if p.startswith(prefix)})
            raise ConfigError(path, f"unknown key (known here: {', '.join(known)})")


def _broadcast(leaf: Leaf, value: Any) -> Any:
    """A single number given for a vector stands for every element."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return (value,) * leaf.param.length if leaf.param.kind == "vector" and number else value


_OVERRIDE = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_.]*?)(?:\[(?P<index>\d+)\])?=(?P<value>.*)$", re.DOTALL)


def _override(flat: dict[str, Any], item: str) -> None:
    """Apply one ``KEY=VALUE`` / ``KEY[i]=VALUE`` (the value parsed as YAML) to ``flat``."""
    m = _OVERRIDE.match(item)
    if not m:
        raise ConfigError(item, "override must look like KEY=VALUE, e.g. osm_adp.rho_inf=0.15")
    key, index = m["key"], m["index"]
    try:
        value = yaml.safe_load(m["value"])
    except yaml.YAMLError:
        raise ConfigError(key, f"value {m['value']!r} is not valid YAML") from None
    leaf = LEAVES.get(key)
    if leaf is None:
        if key in _GROUPS:
            raise ConfigError(key, "is a group of keys; set one of them, e.g. " + _first_in(key))
        raise ConfigError(key, "unknown key")
    if index is None:
        flat[key] = _broadcast(leaf, value)
        return
    if leaf.param.kind != "vector":
        raise ConfigError(key, "is not a list; drop the [index]")
    i, n = int(index), leaf.param.length
    if i >= n:
        raise ConfigError(f"{key}[{i}]", f"index out of range (the list has {n} elements)")
    current = flat.get(key, leaf.default)
    items = list(current) if isinstance(current, (list, tuple)) and len(current) == n else list(leaf.default)
    items[i] = value
    flat[key] = items


def _first_in(group: str) -> str:
    return next(p for p in LEAVES if p.startswith(f"{group}."))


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


def _scenarios_dir() -> Path:
    here = Path(__file__).resolve()
    source = here.parents[1] / "config" / "scenarios"  # a checkout or an editable install
    # Installed (colcon, pip): <prefix>/lib/pythonX.Y/site-packages/auv_sync_ros/config.py, and
    # setup.py puts the library in <prefix>/share/auv_sync_ros/config/scenarios.
    prefix = here.parents[4] if len(here.parents) > 4 else here.parents[1]
    installed = prefix / "share" / "auv_sync_ros" / "config" / "scenarios"
    return source if source.is_dir() or not installed.is_dir() else installed


SCENARIOS_DIR = _scenarios_dir()
"""The scenario library (``--scenario NAME`` is ``config/scenarios/NAME.yaml``; docs/scenarios.md)."""


def scenario_names() -> list[str]:
    """The names of the scenario library, sorted."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml"))


def scenario_file(name: str) -> Path:
    """The file of the library scenario ``name``; ConfigError naming the known ones if there is none."""
    path = SCENARIOS_DIR / f"{name}.yaml"
    if "/" in name or "\\" in name or not path.is_file():
        raise ConfigError("--scenario", f"unknown scenario {name!r} (known: {', '.join(scenario_names())})")
    return path


def load_scenario(
    path: str | Path | None = None, overrides: Iterable[str] = (), scenario: str | None = None
) -> Scenario:
    """Load a scenario: the library's ``scenario``, then the file ``path`` on top of it, then the
    overrides (each layer replaces only the keys it gives; neither: the paper's scenario).

    Raises
    ------
    ConfigError
        Naming the offending key and its constraint, or the unknown scenario name.
    """
    flat: dict[str, Any] = {}
    for source in (scenario_file(scenario) if scenario is not None else None, path):
        if source is not None:
            _walk(read_scenario_file(source), "", flat)
    return scenario_from_dict(_nested(flat), overrides)


def _thrusters_dir() -> Path:
    return SCENARIOS_DIR.parent / "thrusters"


THRUSTERS_DIR = _thrusters_dir()
"""The thruster layout library (``thrusters.layout: NAME`` is ``config/thrusters/NAME.yaml``;
docs/thrusters.md)."""


def layout_names() -> list[str]:
    """The names of the thruster layout library, sorted."""
    return sorted(p.stem for p in THRUSTERS_DIR.glob("*.yaml"))


def layout_file(name: str) -> Path:
    """The file of ``thrusters.layout``: a library name or a path to a YAML file."""
    path = THRUSTERS_DIR / f"{name}.yaml"
    if "/" not in name and "\\" not in name and path.is_file():
        return path
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    known = ", ".join(layout_names())
    raise ConfigError("thrusters.layout", f"unknown layout {name!r} (none, a YAML file, or one of: {known})")


def load_layout(name: str) -> ThrusterLayout:
    """The thruster layout ``name`` (library name or file); ConfigError naming the file and key."""
    path = layout_file(name)
    return layout_from_mapping(read_scenario_file(path), path.stem, str(path))


def resolve_thrusters(sc: Scenario) -> Scenario:
    """``sc`` with its ``thrusters.layout`` loaded into ``thrusters.spec`` (unchanged for none)."""
    th = sc.thrusters
    if not th.on:
        return sc if th.spec is None else replace(sc, thrusters=replace(th, spec=None))
    return replace(sc, thrusters=replace(th, spec=load_layout(th.layout)))


def _nested(flat: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for path, value in flat.items():
        *groups, key = path.split(".")
        node = out
        for g in groups:
            node = node.setdefault(g, {})
        node[key] = value
    return out


def dump_scenario(sc: Scenario) -> str:
    """YAML text of ``sc`` that :func:`load_scenario` reads back to an equal Scenario."""
    return yaml.safe_dump(scenario_to_dict(sc), sort_keys=False, default_flow_style=None)
