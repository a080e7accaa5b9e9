"""The result schema of ``auv-sync bench``: figures, their spread, targets and "not available".

A report is a JSON object (see :func:`validate_report`)::

    {"schema": SCHEMA, "quick": bool, "date": ISO-8601 UTC, "machine": {...},
     "load_average": {"start": [1, 5, 15 min], "end": [...]}, "noise_note": str,
     "figures": [figure, ...], "wall_time_s": float}

and every figure is::

    {"id": "offline.rtf", "group": "offline 200-s mission", "label": "real-time ratio",
     "unit": "x", "value": float | "not available", "reason": str | None,
     "spread": {"n", "median", "p25", "p75", "min", "max", ...} | None,
     "target": {"op": "<=" | ">=", "value": float} | None, "meets_target": bool | None,
     "conditions": {...}}

``value`` is always a finite number or the string :data:`NOT_AVAILABLE` with a ``reason``; a
benchmark that cannot measure a figure says why instead of inventing a number.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

SCHEMA = "auv_sync_ros.bench/1"
NOT_AVAILABLE = "not available"

Figure = dict[str, Any]


def spread(samples: Iterable[float], *, percentiles: Sequence[float] = ()) -> dict[str, float]:
    """Median, quartiles, extremes and count of ``samples`` (plus any extra percentiles).

    Parameters
    ----------
    samples : iterable of float
        At least one finite sample, in the unit of the figure.
    percentiles : sequence of float
        Extra percentiles (0-100) to report as ``p<q>``, e.g. 99 -> ``p99``.

    Raises
    ------
    ValueError
        If there is no sample or a sample is not finite (a measurement bug, never hidden).
    """
    a = np.asarray(list(samples), dtype=float)
    if a.size == 0:
        raise ValueError("no samples")
    if not np.all(np.isfinite(a)):
        raise ValueError("non-finite sample")
    out = {
        "n": float(a.size),
        "median": float(np.median(a)),
        "p25": float(np.percentile(a, 25)),
        "p75": float(np.percentile(a, 75)),
        "min": float(a.min()),
        "max": float(a.max()),
    }
    for q in percentiles:
        out[f"p{q:g}"] = float(np.percentile(a, q))
    return out


def figure(
    fid: str,
    group: str,
    label: str,
    unit: str,
    value: float,
    *,
    spread_: Mapping[str, float] | None = None,
    target: tuple[str, float] | None = None,
    conditions: Mapping[str, Any] | None = None,
) -> Figure:
    """One measured figure; ``target = ("<=", 20.0)`` compares ``value`` with the issue's target."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{fid}: non-finite value {value!r}")
    tgt = None if target is None else {"op": target[0], "value": float(target[1])}
    return {
        "id": fid,
        "group": group,
        "label": label,
        "unit": unit,
        "value": v,
        "reason": None,
        "spread": None if spread_ is None else dict(spread_),
        "target": tgt,
        "meets_target": None if tgt is None else _meets(v, tgt),
        "conditions": dict(conditions or {}),
    }


def not_available(
    fid: str,
    group: str,
    label: str,
    unit: str,
    reason: str,
    *,
    target: tuple[str, float] | None = None,
    conditions: Mapping[str, Any] | None = None,
) -> Figure:
    """A figure the suite could not measure, with the reason (one line)."""
    return {
        "id": fid,
        "group": group,
        "label": label,
        "unit": unit,
        "value": NOT_AVAILABLE,
        "reason": " ".join(str(reason).split()) or "unknown",
        "spread": None,
        "target": None if target is None else {"op": target[0], "value": float(target[1])},
        "meets_target": None,
        "conditions": dict(conditions or {}),
    }


def _meets(v: float, tgt: Mapping[str, Any]) -> bool:
    return v <= tgt["value"] if tgt["op"] == "<=" else v >= tgt["value"]


_FIGURE_KEYS = {"id", "group", "label", "unit", "value", "reason", "spread", "target", "meets_target",
                "conditions"}
_REPORT_KEYS = {"schema", "quick", "date", "machine", "load_average", "noise_note", "figures", "wall_time_s"}


def validate_report(report: Mapping[str, Any]) -> list[str]:
    """Problems with a report's structure ([] if it follows the schema); checks no speed at all."""
    problems: list[str] = []
    missing = _REPORT_KEYS - set(report)
    if missing:
        problems.append(f"report lacks {sorted(missing)}")
    if report.get("schema") != SCHEMA:
        problems.append(f"schema is {report.get('schema')!r}, expected {SCHEMA!r}")
    figs = report.get("figures")
    if not isinstance(figs, list) or not figs:
        return [*problems, "figures must be a non-empty list"]
    seen: set[str] = set()
    for f in figs:
        fid = f.get("id", "?") if isinstance(f, Mapping) else "?"
        if not isinstance(f, Mapping) or set(f) != _FIGURE_KEYS:
            problems.append(f"{fid}: keys must be {sorted(_FIGURE_KEYS)}")
            continue
        if fid in seen:
            problems.append(f"{fid}: duplicate id")
        seen.add(fid)
        v = f["value"]
        if v == NOT_AVAILABLE:
            if not isinstance(f["reason"], str) or not f["reason"]:
                problems.append(f"{fid}: 'not available' without a reason")
        elif isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            problems.append(f"{fid}: value {v!r} is neither a finite number nor {NOT_AVAILABLE!r}")
        sp = f["spread"]
        if sp is not None:
            for k, x in sp.items():
                if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                    problems.append(f"{fid}: spread[{k}] = {x!r} is not a finite number")
        if f["target"] is not None and f["target"].get("op") not in ("<=", ">="):
            problems.append(f"{fid}: target op must be '<=' or '>='")
    try:  # conditions and machine are free-form: they must still be strict JSON
        json.dumps(report, allow_nan=False)
    except (TypeError, ValueError) as exc:
        problems.append(f"report is not strict JSON: {exc}")
    return problems
