"""Running a campaign: chunks of runs on local processes (default) or a Dask cluster, streamed to the store.

Work goes out in chunks of ``plan.chunk`` runs (every controller of a run in the same chunk); a
finished chunk's rows come back to this process, which writes them as one chunk file at once, so
memory stays flat in the number of runs (a worker keeps no trajectory past its mission) and an
interrupted campaign keeps every finished chunk.

Local (``concurrent.futures.ProcessPoolExecutor``, all cores): a worker process that dies breaks
the pool (``BrokenProcessPool``); the unfinished chunks go to a new pool, up to
:data:`MAX_POOL_RESTARTS` times. Dask (``--scheduler``): the scheduler itself re-runs the tasks of a
worker that dies (``distributed.scheduler.allowed-failures``), and ``retries`` covers a task error.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from auv_sync_ros.campaign import _engine
from auv_sync_ros.campaign.spec import SEA_SEED, CampaignPlan
from auv_sync_ros.campaign.store import Store
from auv_sync_ros.errors import AuvSyncError, ConfigError

MAX_POOL_RESTARTS = 3
"""Local pool rebuilds after a worker died before the campaign gives up (its results kept)."""

SCHEDULER_TIMEOUT_S = 7.0
"""How long ``--scheduler`` may take to answer before the campaign stops with exit 2: with the
process start (~1-2 s) the command ends within the 10 s a user is promised (issue 14)."""

Chunk = tuple[int, ...]
Progress = Callable[[int, int], None]


def run_chunk(plan: CampaignPlan, run_ids: Sequence[int]) -> list[dict[str, Any]]:
    """Rows of the runs ``run_ids``: one per (run, controller), in that order (runs in a worker)."""
    rows = []
    for i in run_ids:
        sc = plan.scenario(i)
        values = plan.values(i)
        values[SEA_SEED] = sc.seed
        for c in plan.controllers:
            rows.append({"run_id": i, "controller": c, **values, **_engine.run_mission(sc, c)})
    return rows


MAX_CHUNK = 16
"""Largest automatic chunk (runs): small enough that a Ctrl-C or a dead worker loses little, large
enough that a ~40 ms mission is not dominated by the per-chunk cost (a few ms: pickling, one file)."""


def chunk_size(n_todo: int, slots: int) -> int:
    """Runs per chunk: about four chunks per worker slot (load balance), at most :data:`MAX_CHUNK`."""
    return max(1, min(MAX_CHUNK, -(-n_todo // (4 * max(1, slots)))))


def chunks_of(todo: Sequence[int], size: int) -> list[Chunk]:
    return [tuple(todo[k : k + size]) for k in range(0, len(todo), size)]


def _quiet_worker() -> None:
    # Ctrl-C on a terminal reaches the whole process group: the parent stops the workers itself,
    # so they ignore it rather than each printing a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _context() -> multiprocessing.context.BaseContext:
    # forkserver, not fork: this process runs pyarrow's (and, under pytest, Dask's) threads, and a
    # fork copies their locks; the server imports the engine once, so each worker still starts fast.
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["auv_sync_ros.campaign.runner"])
    return ctx


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (a chunk in flight is re-run next time)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown() forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.kill()
    for p in procs:
        p.join(timeout=5)


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
WAIT_POLL_S = 0.2
"""How long one wait for a finished chunk lasts before a held-back signal is acted on (s)."""


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM that arrive inside are acted on at its end, with the handlers there were.

    Why: ``concurrent.futures.wait`` first takes the lock of every future it waits on (a campaign
    of chunk 1 has thousands); a KeyboardInterrupt raised while it takes them leaves the ones taken
    held for ever, and the executor's manager thread, failing those futures when the pool is
    stopped, blocks on one, which interpreter exit then joins: the campaign printed "interrupted"
    and never exited (test_signals_background, once in a few fresh clones' suites)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _frame: got.append(signum)) for s in _STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if got:
            signal.raise_signal(got[0])  # now, outside the wait: the handler of before raises


def local_results(
    plan: CampaignPlan, chunks: Sequence[Chunk], workers: int, log: Callable[[str], None]
) -> Iterator[tuple[Chunk, list[dict[str, Any]]]]:
    """Run ``chunks`` on ``workers`` local processes; yield each (chunk, rows) as it finishes."""
    pending = list(chunks)
    restarts = 0
    while pending:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=_quiet_worker)
        futures: dict[Future[list[dict[str, Any]]], Chunk] = {
            pool.submit(run_chunk, plan, c): c for c in pending
        }
        broken = False
        try:
            while futures:
                with _signals_held():
                    done, _ = wait(futures, timeout=WAIT_POLL_S, return_when=FIRST_COMPLETED)
                for f in done:
                    chunk = futures.pop(f)
                    try:
                        rows = f.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    pending.remove(chunk)
                    yield chunk, rows
                if broken:
                    break
        finally:
            _stop_pool(pool)
        if broken:
            restarts += 1
            if restarts > MAX_POOL_RESTARTS:
                raise AuvSyncError(
                    f"a worker process died {restarts} times; finished chunks are kept, "
                    "run the same command again to complete the rest"
                )
            log(f"a worker process died; re-running {len(pending)} unfinished chunk(s) on a new pool")


def connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``; ConfigError after
    :data:`SCHEDULER_TIMEOUT_S` if none answers."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "--scheduler", "needs the dask distributed package (pip install distributed)"
        ) from None
    try:
        return Client(address, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            "--scheduler", f"no Dask scheduler answered at {address} within {SCHEDULER_TIMEOUT_S:g} s ({why})"
        ) from None


def dask_results(
    plan: CampaignPlan, chunks: Sequence[Chunk], client: Any
) -> Iterator[tuple[Chunk, list[dict[str, Any]]]]:
    """Run ``chunks`` as Dask tasks; yield each (chunk, rows) as it finishes (``as_completed``)."""
    from distributed import as_completed

    plan_f = client.scatter(plan, broadcast=True)
    futures = {client.submit(run_chunk, plan_f, c, pure=False, retries=2): c for c in chunks}
    try:
        for f in as_completed(futures):
            yield futures[f], f.result()
    finally:
        client.cancel(list(futures))


def run_campaign(
    plan: CampaignPlan,
    store: Store,
    *,
    workers: int | None = None,
    client: Any = None,
    progress: Callable[[int, int, float], None] | None = None,
    log: Callable[[str], None] = lambda msg: None,
) -> int:
    """Run every run not yet in ``store``; return how many were run now.

    Parameters
    ----------
    workers : int, optional
        Local processes (default: every core); ignored with ``client``.
    client : distributed.Client, optional
        Run on this Dask cluster instead.
    progress : callable, optional
        ``progress(done, total, t_elapsed_s)`` after each chunk (done counts runs of earlier sessions too).

    Raises
    ------
    KeyboardInterrupt
        After stopping the workers; every finished chunk is already on disk.
    """
    done = store.done_runs()
    todo = [i for i in range(plan.n_runs) if i not in done]
    n_done, t0 = len(done), time.monotonic()
    if progress is not None:
        progress(n_done, plan.n_runs, 0.0)
    if todo and client is not None:
        client.run(_engine.prepare, list(plan.controllers))
    elif todo:
        _engine.prepare(plan.controllers)
    if client is not None:
        slots = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
        chunks = chunks_of(todo, plan.chunk or chunk_size(len(todo), slots))
        results = dask_results(plan, chunks, client)
    else:
        workers = workers or os.cpu_count() or 1
        chunks = chunks_of(todo, plan.chunk or chunk_size(len(todo), workers))
        results = local_results(plan, chunks, workers, log)
    try:
        for chunk, rows in results:
            store.write_chunk(chunk, rows)
            n_done += len(chunk)
            if progress is not None:
                progress(n_done, plan.n_runs, time.monotonic() - t0)
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()
    return len(todo)
