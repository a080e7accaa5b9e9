"""The campaign spec: parsing, validation and expansion into runs (docs/campaigns.md).

A spec is a YAML mapping::

    scenario: nominal        # a library name (config/scenarios/) or a scenario file (relative to the spec)
    duration: 200            # optional, s
    controllers: [osm_adp, adp]
    seed: 7                  # the campaign's seed (draws and the sea conditions' seed of each run)
    samples: 500             # draws of the distributions; the grids are crossed with them
    set: {KEY: VALUE}        # optional fixed overrides, as --set
    vary:                    # any key --set accepts, KEY[i] for one element
      slave.eta0[0]: {uniform: [-1.0, 3.0]}
      osm_adp.mu: {linspace: [0.2, 1.0, 5]}

Run ``i`` (``0 <= i < grid_points * samples``) is grid point ``g = i // samples`` (the grids'
cartesian product, first key slowest) and sample ``j = i % samples``. Its draws come from
``numpy.random.default_rng(SeedSequence([seed, j]))``: one draw per distribution key in spec order,
then the sea conditions' seed (scenario key ``seed``, unless ``vary`` or ``set`` give it). A run's
values therefore depend only on (spec, i), never on chunking or workers, and sample ``j`` sees the
same draws at every grid point (common random numbers: a sweep compares grid points on the same
offsets and seas). A run is the scenario ``load_scenario(file, overrides, name)`` with the
overrides of :meth:`CampaignPlan.overrides`, exactly what ``auv-sync simulate --set`` builds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auv_sync_ros.config import LEAVES, read_scenario_file, scenario_file, scenario_from_dict
from auv_sync_ros.core import CONTROLLERS
from auv_sync_ros.core.scenario import Scenario
from auv_sync_ros.errors import ConfigError

MAX_MISSIONS = 20_000
"""Missions (runs x controllers) a spec may expand to without ``--yes``: the one place of the cap."""

DISTRIBUTIONS = ("uniform", "normal", "loguniform")
GRIDS = ("values", "linspace")
TOP_KEYS = ("scenario", "duration", "controllers", "seed", "samples", "set", "vary", "chunk", "heatmap")
SEA_SEED = "seed"
"""The scenario key of the sea conditions' seed (``Scenario.seed``), one per run."""

_KEY = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_.]*?)(?:\[(?P<index>\d+)\])?$")


@dataclass(frozen=True)
class Axis:
    """One ``vary`` entry.

    Attributes
    ----------
    key : str
        As written (``slave.eta0[0]``): the override's key and the table's column name.
    kind : str
        ``uniform``, ``normal``, ``loguniform`` (drawn per sample) or ``values`` (a grid; linspace
        is expanded to values).
    args : tuple
        (low, high), (mean, std), or the grid's values.
    """

    key: str
    kind: str
    args: tuple[Any, ...]

    @property
    def is_grid(self) -> bool:
        return self.kind == "values"

    def draw(self, rng: np.random.Generator) -> float:
        """One value of a distribution axis (one generator call, so the stream's use is fixed)."""
        a, b = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a, b))
        if self.kind == "normal":
            return float(rng.normal(a, b))
        return float(math.exp(rng.uniform(math.log(a), math.log(b))))


def format_value(value: Any) -> str:
    """``value`` as the text of a ``--set KEY=VALUE`` that YAML reads back to the same value.

    Floats use ``repr`` (shortest round-trip form); PyYAML reads ``1e-05`` as a string, so an
    exponent without a point gets ``.0``.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        if "e" in text and "." not in text:
            mant, exp = text.split("e")
            text = f"{mant}.0e{exp}"
        return text
    if isinstance(value, int):
        return str(value)
    return json.dumps(value)  # a YAML flow scalar / list


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(key, f"must be a finite number, got {v!r}")
    return float(v)


def _int(key: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(key, f"must be an integer >= {lo}, got {v!r}")
    return v


def _leaf_of(key: str, where: str) -> tuple[str, int | None]:
    m = _KEY.match(key) if isinstance(key, str) else None
    if not m:
        raise ConfigError(where, "must look like KEY or KEY[i], e.g. slave.eta0[0]")
    name, index = m["key"], m["index"]
    leaf = LEAVES.get(name)
    if leaf is None:
        raise ConfigError(where, "unknown key (any key --set accepts; docs/parameters.md)")
    if index is not None:
        if leaf.param.kind != "vector":
            raise ConfigError(where, "is not a list; drop the [index]")
        if int(index) >= leaf.param.length:
            raise ConfigError(where, f"index out of range (the list has {leaf.param.length} elements)")
    return name, None if index is None else int(index)


def _axis(key: Any, body: Any) -> Axis:
    where = f"vary.{key}"
    name, _ = _leaf_of(key, where)
    kind = LEAVES[name].param.kind
    if not isinstance(body, Mapping) or len(body) != 1:
        raise ConfigError(where, f"must be one of {{{': ..., '.join(DISTRIBUTIONS + GRIDS)}: ...}}")
    ((form, args),) = body.items()
    if form not in DISTRIBUTIONS + GRIDS:
        raise ConfigError(where, f"unknown form {form!r} (one of {', '.join(DISTRIBUTIONS + GRIDS)})")
    if form == "values":
        if not isinstance(args, list) or not args:
            raise ConfigError(f"{where}.values", "must be a non-empty list")
        if kind == "vector" and not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in args
        ):
            # One table column holds one number per run: a list key's grid sets every element alike.
            raise ConfigError(
                f"{where}.values",
                "a list key's grid takes numbers (each sets every element); use KEY[i] to vary one element",
            )
        return Axis(key, "values", tuple(args))
    numeric = kind in ("float", "vector") or (form == "linspace" and kind == "float")
    if not numeric:
        raise ConfigError(where, f"{form} needs a float key ({name} is {kind}); use values: [...]")
    n_args = 3 if form == "linspace" else 2
    if not isinstance(args, list) or len(args) != n_args:
        raise ConfigError(f"{where}.{form}", f"must be a list of {n_args} numbers")
    if form == "linspace":
        lo, hi = _number(f"{where}.linspace", args[0]), _number(f"{where}.linspace", args[1])
        n = _int(f"{where}.linspace[2]", args[2], 1)
        return Axis(key, "values", tuple(float(v) for v in np.linspace(lo, hi, n)))
    a, b = (_number(f"{where}.{form}", v) for v in args)
    if form == "normal":
        if b <= 0.0:
            raise ConfigError(f"{where}.normal", f"std must be > 0, got {b!r}")
    elif a >= b:
        raise ConfigError(f"{where}.{form}", f"low must be < high, got [{a!r}, {b!r}]")
    elif form == "loguniform" and a <= 0.0:
        raise ConfigError(f"{where}.loguniform", f"low must be > 0, got {a!r}")
    return Axis(key, form, (a, b))


def _base_mapping(
    spec: Mapping[str, Any], base_dir: Path
) -> tuple[str, dict[str, Any], str | None, str | None]:
    """The base scenario's mapping (library file then scenario file), and how to name it for simulate."""
    ref = spec.get("scenario")
    if ref is None:
        return "the paper's scenario", {}, None, None
    if not isinstance(ref, str) or not ref:
        raise ConfigError("scenario", "must be a library name or a scenario file path")
    if ref.endswith((".yaml", ".yml")) or "/" in ref:
        path = (base_dir / ref).resolve()
        return f"scenario file {path}", read_scenario_file(path), None, str(path)
    try:
        data = read_scenario_file(scenario_file(ref))
    except ConfigError as exc:
        raise ConfigError("scenario", exc.constraint) from None
    return f"library scenario {ref}", data, ref, None


@dataclass(frozen=True)
class CampaignPlan:
    """A validated spec, expanded: what every run is, without running anything.

    Attributes
    ----------
    spec : dict
        The spec as read (plain YAML types; sent to workers to rebuild the plan).
    base : dict
        The base scenario's mapping in the scenario-file layout (the library file's, then the
        scenario file's keys): workers need no file of this machine.
    fixed : tuple of str
        ``KEY=VALUE`` overrides every run gets (``set``, then ``duration``).
    axes : tuple of Axis
        The ``vary`` entries in spec order.
    chunk : int or None
        Runs per chunk (None: :func:`~auv_sync_ros.campaign.runner.chunk_size` picks it); the
        results never depend on it.
    """

    spec: dict[str, Any]
    base: dict[str, Any]
    describe: str
    library: str | None
    config_path: str | None
    controllers: tuple[str, ...]
    seed: int
    samples: int
    fixed: tuple[str, ...]
    axes: tuple[Axis, ...]
    chunk: int | None
    heatmap: str | None

    @property
    def grid_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.is_grid)

    @property
    def grid_points(self) -> int:
        return math.prod(len(a.args) for a in self.grid_axes)

    @property
    def n_runs(self) -> int:
        return self.grid_points * self.samples

    @property
    def n_missions(self) -> int:
        return self.n_runs * len(self.controllers)

    @property
    def columns(self) -> tuple[str, ...]:
        """The varied keys' columns of the table (spec order), then ``seed`` unless varied."""
        keys = tuple(a.key for a in self.axes)
        return keys if SEA_SEED in keys else (*keys, SEA_SEED)

    @property
    def seeds_fixed(self) -> bool:
        """True if ``set`` or ``vary`` give the sea seed (then no per-run seed is drawn)."""
        return any(a.key == SEA_SEED for a in self.axes) or any(
            f.startswith(f"{SEA_SEED}=") for f in self.fixed
        )

    def values(self, i: int) -> dict[str, Any]:
        """Run ``i``'s value of every varied key (spec order), then the drawn sea seed (unless given)."""
        if not 0 <= i < self.n_runs:
            raise ConfigError("run", f"run id {i} is out of range (0..{self.n_runs - 1})")
        g, j = divmod(i, self.samples)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, j]))
        grid = self._grid_point(g)
        out: dict[str, Any] = {}
        for a in self.axes:
            out[a.key] = grid[a.key] if a.is_grid else a.draw(rng)
        if not self.seeds_fixed:
            out[SEA_SEED] = int(rng.integers(0, 2**31 - 1))
        return out

    def _grid_point(self, g: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for a in reversed(self.grid_axes):  # first key slowest
            g, r = divmod(g, len(a.args))
            out[a.key] = a.args[r]
        return out

    def overrides(self, i: int) -> list[str]:
        """``KEY=VALUE`` overrides of run ``i`` in the order applied (fixed ones first)."""
        return [*self.fixed, *(f"{k}={format_value(v)}" for k, v in self.values(i).items())]

    def scenario(self, i: int) -> Scenario:
        """The Scenario of run ``i``.

        Raises
        ------
        ConfigError
            ``run i: KEY: constraint`` if a drawn or grid value is refused by the schema.
        """
        try:
            return scenario_from_dict(self.base, self.overrides(i))
        except ConfigError as exc:
            values = {k: v for k, v in self.values(i).items() if k == exc.key or k.startswith(f"{exc.key}[")}
            got = "".join(f" ({k} = {v!r})" for k, v in values.items())
            raise ConfigError(f"run {i}: {exc.key}", f"{exc.constraint}{got}") from None

    def simulate_command(self, i: int, controller: str) -> str:
        """The ``auv-sync simulate`` command that reproduces run ``i`` of ``controller``."""
        src = (f"--scenario {self.library}" if self.library else "") + (
            f" --config {self.config_path}" if self.config_path else ""
        )
        sets = " ".join(f"--set '{o}'" for o in self.overrides(i))
        return f"auv-sync simulate {src.strip()} --controller {controller} {sets} --out DIR".replace(
            "  ", " "
        )

    def fingerprint(self) -> str:
        """Hash of what determines the results (spec without ``chunk``/``heatmap``, and the base scenario)."""
        spec = {k: v for k, v in self.spec.items() if k not in ("chunk", "heatmap")}
        # sort_keys for a stable text; the vary order, which fixes the draws, is kept by the axes list.
        axes = [[a.key, a.kind, list(a.args)] for a in self.axes]
        text = json.dumps({"spec": spec, "axes": axes, "base": self.base}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan_from_dict(
    spec: Any, base_dir: str | Path = ".", *, check_runs: bool = False, base: Mapping[str, Any] | None = None
) -> CampaignPlan:
    """Validate ``spec`` (the YAML mapping) and expand it.

    Parameters
    ----------
    spec : mapping
        The campaign spec.
    base_dir : path
        Where a relative ``scenario`` file is looked up (the spec file's directory).
    base : mapping, optional
        A base scenario mapping (scenario-file layout) instead of the spec's ``scenario`` key
        (the benchmark's scenario, built from its own --config/--set).
    check_runs : bool
        Also build every run's Scenario (:func:`check_all_runs`; call it after :func:`check_cap`).

    Raises
    ------
    ConfigError
        One line naming the key (or the run and key) and the problem.
    """
    if not isinstance(spec, Mapping):
        raise ConfigError("<spec>", "must be a YAML mapping (scenario, controllers, samples, vary, ...)")
    for k in spec:
        if k not in TOP_KEYS:
            raise ConfigError(str(k), f"unknown spec key (known: {', '.join(TOP_KEYS)})")
    spec = dict(spec)
    if base is None:
        describe, base, library, config_path = _base_mapping(spec, Path(base_dir))
    else:
        if "scenario" in spec:
            raise ConfigError("scenario", "give either a scenario key or a base mapping")
        describe, base, library, config_path = "the given scenario", dict(base), None, None
    ctrls = spec.get("controllers", ["osm_adp", "adp"])
    if not isinstance(ctrls, list) or not ctrls:
        raise ConfigError("controllers", "must be a non-empty list of controller names")
    for c in ctrls:
        if c not in CONTROLLERS:
            raise ConfigError("controllers", f"unknown controller {c!r} (one of {', '.join(CONTROLLERS)})")
    if len(set(ctrls)) != len(ctrls):
        raise ConfigError("controllers", "each controller once")
    seed = _int("seed", spec.get("seed", 0), 0)
    vary = spec.get("vary") or {}
    if not isinstance(vary, Mapping):
        raise ConfigError("vary", "must be a mapping KEY: {form: [...]}")
    axes = tuple(_axis(k, v) for k, v in vary.items())
    has_draws = any(not a.is_grid for a in axes)
    if "samples" not in spec and has_draws:
        raise ConfigError("samples", "required when vary has distributions (uniform, normal, loguniform)")
    samples = _int("samples", spec.get("samples", 1), 0)
    sets = spec.get("set") or {}
    if not isinstance(sets, Mapping):
        raise ConfigError("set", "must be a mapping KEY: VALUE")
    fixed = []
    for k, v in sets.items():
        _leaf_of(k, f"set.{k}")
        fixed.append(f"{k}={format_value(v)}")
    if "duration" in spec:
        fixed.append(f"duration={format_value(_number('duration', spec['duration']))}")
    vary_keys = {a.key for a in axes}
    for f in fixed:
        if f.split("=", 1)[0] in vary_keys:
            raise ConfigError(f.split("=", 1)[0], "is both fixed (set/duration) and varied")
    heatmap = spec.get("heatmap")
    if heatmap is not None and not isinstance(heatmap, str):
        raise ConfigError("heatmap", "must be a metric column name, e.g. settling_time_s.x")
    plan = CampaignPlan(
        spec=spec, base=base, describe=describe, library=library, config_path=config_path,
        controllers=tuple(ctrls), seed=seed, samples=samples, fixed=tuple(fixed), axes=axes,
        chunk=None if spec.get("chunk") is None else _int("chunk", spec["chunk"], 1), heatmap=heatmap,
    )  # fmt: skip
    if plan.n_runs == 0:
        raise ConfigError("samples", "the spec expands to zero runs")
    # The base scenario with the fixed overrides, then every grid value and distribution bound:
    # the schema's message names the vary key before any run is drawn.
    try:
        scenario_from_dict(base, fixed)
    except ConfigError as exc:
        raise ConfigError(exc.key if exc.key != "<file>" else "scenario", exc.constraint) from None
    for a in axes:
        probes = a.args if a.is_grid else ((a.args[0],) if a.kind == "normal" else a.args)
        for v in probes:
            try:
                scenario_from_dict(base, [*fixed, f"{a.key}={format_value(v)}"])
            except ConfigError as exc:
                raise ConfigError(f"vary.{a.key}", f"value {v!r}: {exc.constraint}") from None
    if check_runs:
        check_all_runs(plan)
    return plan


def check_all_runs(plan: CampaignPlan, limit: int | None = None) -> None:
    """Build every run's Scenario (about 1 ms each): a refused draw is named before anything runs."""
    for i in range(plan.n_runs if limit is None else min(limit, plan.n_runs)):
        plan.scenario(i)


def load_plan(path: str | Path, *, check_runs: bool = False) -> CampaignPlan:
    """Read and validate the spec file ``path`` (:func:`plan_from_dict`)."""
    p = Path(path)
    data = read_scenario_file(p)  # the same YAML reading and one-line errors as a scenario file
    return plan_from_dict(data, p.resolve().parent, check_runs=check_runs)


def check_cap(plan: CampaignPlan, yes: bool) -> None:
    """Refuse a campaign of more than :data:`MAX_MISSIONS` missions unless ``yes``."""
    if plan.n_missions > MAX_MISSIONS and not yes:
        raise ConfigError(
            "samples",
            f"the spec expands to {plan.n_runs} runs x {len(plan.controllers)} "
            f"controllers = {plan.n_missions} missions, more than {MAX_MISSIONS}; "
            "pass --yes to run them",
        )


def grid_of(plan: CampaignPlan) -> Sequence[tuple[Any, ...]]:
    """Every grid point (values in grid-axis order), in run order."""
    return list(itertools.product(*(a.args for a in plan.grid_axes)))
