"""Compiling the core's kernels with numba: one source per equation, compiled where it pays.

A *kernel* is a module-level function of floats, tuples, arrays and parameter objects (read by
attribute). :func:`compile_kernels` builds a numba dispatcher of each from the function's own code
object over a copy of its module's globals in which every other kernel is its dispatcher, so
compiled kernels call compiled kernels and the modules themselves stay untouched: the Python
function and the compiled one are the same code (``docs/fast-core.md``).

Two users: the compiled mission (:mod:`auv_sync_ros.core.fast`) and the navigation filter
(:func:`auv_sync_ros.core.navigation.estimator.kernels`), which compiles its predict/update kernels
at its first use, under :func:`cache_lock`, into :func:`cache_dir` (a directory named by a hash of
the sources, so an edited equation is never served from a stale cache). Without numba installed
:func:`compiled_kernels` hands back the Python functions (the same code, slower).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import types
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

Kernels = dict[types.ModuleType, tuple[str, ...]]


class VehicleConsts(NamedTuple):
    """What the kernels read of a :class:`~auv_sync_ros.core.vehicle.VehicleParams` (same names)."""

    inertia: tuple[float, ...]
    inv_inertia: tuple[float, ...]
    linear_damping: tuple[float, ...]
    quadratic_damping: tuple[float, ...]
    bg: float
    weight: float

    @classmethod
    def of(cls, p: Any) -> VehicleConsts:
        return cls(_floats(p.inertia), _floats(p.inv_inertia), _floats(p.linear_damping),
                   _floats(p.quadratic_damping), float(p.bg), float(p.weight))  # fmt: skip


def _floats(v: Iterable[Any]) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def cache_base() -> Path:
    """``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/auv_sync_ros/numba`` (``~/.cache/...``)."""
    return Path(os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "auv_sync_ros", "numba"
    ))  # fmt: skip


def cache_dir(tag: str, files: Iterable[str]) -> Path:
    """``cache_base() / <tag>-<hash>``: the hash of ``files``, this module and numba's version."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for path in (*files, __file__):
        h.update(Path(path).read_bytes())
    return cache_base() / f"{tag}-{h.hexdigest()[:16]}"


@contextmanager
def cache_lock(d: Path) -> Iterator[None]:
    """An exclusive ``flock`` of the cache directory ``d`` (``d.lock`` beside it), for the block."""
    d.mkdir(parents=True, exist_ok=True)
    with open(d.with_name(d.name + ".lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def compile_kernels(kernels: Kernels, cache: bool = True, inline: Iterable[str] = ()) -> dict[str, Any]:
    """numba dispatchers of the named module functions, each built from the function's own code object.

    Every module's globals are copied and the originals of all the kernels in the copy are
    replaced by their dispatchers, so that a compiled kernel calls compiled kernels (numba
    resolves globals at the first call). The Python modules themselves are left untouched.
    ``inline``: kernels compiled ``inline="always"`` (one taking a function argument must be:
    numba cannot cache a function that is passed a function value, a call after inlining it can).
    """
    import numba

    inlined = set(inline)
    originals = {id(getattr(m, n)): n for m, names in kernels.items() for n in names}
    out: dict[str, Any] = {}
    scopes = []
    for mod, names in kernels.items():
        g = dict(mod.__dict__)
        scopes.append(g)
        for n in names:
            f = getattr(mod, n)
            clone = types.FunctionType(f.__code__, g, n, f.__defaults__, f.__closure__)
            clone.__qualname__ = f.__qualname__
            clone.__module__ = f.__module__
            out[n] = numba.njit(cache=cache, inline="always" if n in inlined else "never")(clone)
    for g in scopes:
        for key, value in list(g.items()):
            if callable(value) and id(value) in originals:
                g[key] = out[originals[id(value)]]
    return out


def compiled_kernels(
    tag: str, kernels: Kernels, inline: Iterable[str], warm: Callable[[dict[str, Any]], None]
) -> dict[str, Any]:
    """The dispatchers of ``kernels`` cached under ``cache_dir(tag, ...)``, compiled or loaded now.

    ``warm(dispatchers)`` calls each entry point with arguments of every type it will be called
    with, under :func:`cache_lock`: processes starting at once (two estimator nodes, test workers)
    compile once, the others wait and load from the disk. Without numba: the Python functions.
    """
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency; the code runs without it
        return {n: getattr(m, n) for m, names in kernels.items() for n in names}
    d = cache_dir(tag, sorted({str(m.__file__) for m in kernels}))
    old = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    numba.config.CACHE_DIR = str(d)  # type: ignore[attr-defined]  # read as each dispatcher is made
    try:
        out = compile_kernels(kernels, inline=inline)
    finally:
        numba.config.CACHE_DIR = old  # type: ignore[attr-defined]
    with cache_lock(d):
        warm(out)
    return out


def compiles_seen(dispatchers: Iterable[Any]) -> int:
    """How many signatures of ``dispatchers`` this process compiled rather than loaded from the cache."""
    return sum(sum(d.stats.cache_misses.values()) for d in dispatchers if hasattr(d, "stats"))
