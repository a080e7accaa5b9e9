"""The result store of one campaign directory: manifest, chunk files, the assembled table.

Layout of ``DIR``::

    campaign.json              the spec, its fingerprint, the run count (written first)
    chunks/runs-*.parquet      one file per finished chunk of runs (every controller of each run)
    runs.parquet, runs.csv     the table, assembled once every run is done
    summary.md, figures/       statistics and figures (:mod:`auv_sync_ros.campaign.summary`)

Every file is written to a temporary name in the same directory and renamed, so a killed campaign
never leaves a half file under a final name; what counts as done is the set of run ids in the
chunk files, whatever chunking wrote them (a resumed campaign may chunk the rest differently).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from auv_sync_ros.campaign.spec import SEA_SEED, CampaignPlan
from auv_sync_ros.config import LEAVES
from auv_sync_ros.errors import ConfigError

MANIFEST = "campaign.json"
CHUNKS = "chunks"
TABLE = "runs.parquet"
CSV = "runs.csv"
FLAGS = ("envelope_kept", "settled", "saturated")
_KIND_TYPES = {
    "float": pa.float64(),
    "vector": pa.float64(),
    "int": pa.int64(),
    "bool": pa.bool_(),
    "str": pa.string(),
}


def schema(plan: CampaignPlan, metrics: Mapping[str, type]) -> pa.Schema:
    """The table's columns: run_id, controller, the varied keys, seed, the metrics, flags, status."""
    cols: list[pa.Field] = [pa.field("run_id", pa.int64()), pa.field("controller", pa.string())]
    for key in plan.columns:
        kind = "int" if key == SEA_SEED else LEAVES[key.split("[")[0]].param.kind
        cols.append(pa.field(key, _KIND_TYPES[kind]))
    cols += [pa.field(k, pa.int64() if t is int else pa.float64()) for k, t in metrics.items()]
    cols += [pa.field(k, pa.bool_()) for k in FLAGS]
    cols += [pa.field("status", pa.string()), pa.field("message", pa.string())]
    return pa.schema(cols)


def _atomic(path: Path, write: Any) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    """Write ``text`` atomically (temp file + rename)."""
    _atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


class Store:
    """The campaign directory ``out`` for ``plan`` (created, or checked to hold the same campaign).

    Raises
    ------
    ConfigError
        ``--out`` names a file, an unwritable place, a directory of something else, or a campaign of
        another spec (its fingerprint differs).
    """

    def __init__(self, out: str | Path, plan: CampaignPlan, metrics: Mapping[str, type]) -> None:
        self.out = Path(out)
        self.plan = plan
        self.schema = schema(plan, metrics)
        manifest = self.out / MANIFEST
        if self.out.exists() and not self.out.is_dir():
            raise ConfigError("--out", f"{self.out} exists and is not a directory")
        if manifest.is_file():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                raise ConfigError("--out", f"{manifest} is unreadable; use another --out") from None
            if old.get("fingerprint") != plan.fingerprint():
                raise ConfigError(
                    "--out",
                    f"{self.out} holds a different campaign (spec fingerprint "
                    f"{old.get('fingerprint')}, this spec {plan.fingerprint()}); use another --out",
                )
        elif self.out.is_dir() and any(p for p in self.out.iterdir() if not p.name.startswith(".")):
            raise ConfigError("--out", f"{self.out} is not empty and holds no campaign; use a new directory")
        try:
            (self.out / CHUNKS).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError("--out", f"cannot create {self.out} ({exc.strerror})") from None
        if not manifest.is_file():
            write_text(manifest, json.dumps({
                "fingerprint": plan.fingerprint(), "spec": plan.spec, "scenario": plan.describe,
                "runs": plan.n_runs, "controllers": list(plan.controllers),
            }, indent=2, default=str) + "\n")  # fmt: skip
        for stale in (self.out / CHUNKS).glob(".*.tmp"):  # a killed writer's leftovers, never counted
            stale.unlink(missing_ok=True)

    def chunk_files(self) -> list[Path]:
        return sorted((self.out / CHUNKS).glob("runs-*.parquet"))

    def done_runs(self) -> set[int]:
        """Run ids whose rows are in a finished chunk file."""
        done: set[int] = set()
        for f in self.chunk_files():
            done.update(pq.read_table(f, columns=["run_id"]).column("run_id").to_pylist())
        return done

    def write_chunk(self, run_ids: Sequence[int], rows: Iterable[dict[str, Any]]) -> Path:
        """Write the rows of the runs ``run_ids`` as one chunk file (atomically)."""
        table = pa.Table.from_pylist(list(rows), schema=self.schema)
        path = self.out / CHUNKS / f"runs-{min(run_ids):07d}-{max(run_ids):07d}-{len(run_ids)}.parquet"
        _atomic(path, lambda tmp: pq.write_table(table, tmp))
        return path

    def assemble(self) -> pa.Table:
        """Concatenate the chunks into ``runs.parquet`` and ``runs.csv``, sorted by run then controller."""
        table = pa.concat_tables([pq.read_table(f, schema=self.schema) for f in self.chunk_files()])
        order = {c: k for k, c in enumerate(self.plan.controllers)}
        rank = pa.array([order[c] for c in table.column("controller").to_pylist()], pa.int64())
        table = table.append_column("_rank", rank).sort_by([("run_id", "ascending"), ("_rank", "ascending")])
        table = table.drop_columns(["_rank"])
        _atomic(self.out / TABLE, lambda tmp: pq.write_table(table, tmp))
        _atomic(self.out / CSV, lambda tmp: pacsv.write_csv(table, tmp))
        return table


def read_table(out: str | Path) -> pa.Table:
    """The assembled table of a finished campaign directory."""
    return pq.read_table(Path(out) / TABLE)
