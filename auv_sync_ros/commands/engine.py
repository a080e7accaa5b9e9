"""``--engine python|compiled|auto`` of ``auv-sync simulate`` and ``compare``: which core runs a mission.

``python`` is :func:`auv_sync_ros.core.simulate` (every scenario and controller, a progress bar);
``compiled`` is :func:`auv_sync_ros.core.fast.simulate_fast` (the same kernels compiled by numba,
the same Trajectory; a fresh process pays a compile, ~1 min, or a load from numba's disk cache,
~2 s; then a 200-s mission takes ~0.05 s). ``auto`` (the default) takes the compiled core only
when it pays: its cache is warm and the Python missions would take longer than loading it
(:data:`WARM_LOAD_S`, :data:`PYTHON_S_PER_MISSION_S`; measured in docs/fast-core.md). Where the
compiled core does not implement what the mission asks (:class:`~auv_sync_ros.errors.UnsupportedError`),
``auto`` runs Python and says why; ``compiled`` refuses with that line (exit 2).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from auv_sync_ros.errors import ConfigError, UnsupportedError

if TYPE_CHECKING:
    from auv_sync_ros.core.scenario import Scenario
    from auv_sync_ros.core.sim import Progress, Trajectory

ENGINES = ("auto", "python", "compiled")

WARM_LOAD_S = 2.0
"""Wall time of a fresh process's first compiled mission with a warm cache: numba's import and the
load of the compiled code (~2 s idle; docs/fast-core.md, "One mission from the command line")."""

PYTHON_S_PER_MISSION_S = 0.005
"""Python core's wall time per simulated second of one controller's mission (0.5-1 s per 200 s
nominal idle; the harsh sea takes ~2x: the figure is the nominal one, so ``auto`` leans to Python).
With :data:`WARM_LOAD_S` the break-even is 400 s of missions: one 200-s mission stays in Python
(measured side by side: the warm compiled run is no faster), three controllers go compiled."""


def add_engine_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--engine", choices=ENGINES, default="auto",
        help="mission core: python (core.simulate), compiled (core.fast, numba: ~1 min to compile once, "
        "~2 s to load, then ~20x faster) or auto (default: compiled when its cache is warm and the "
        "missions outlast its load, else python)",
    )  # fmt: skip


@dataclass(frozen=True)
class Choice:
    """The engine that runs and why (one line for the user)."""

    engine: str
    reason: str


def choose(engine: str, scenario: Scenario, controllers: Sequence[str]) -> Choice:
    """The engine for ``controllers`` on ``scenario`` under ``--engine engine``.

    Raises
    ------
    ConfigError
        ``--engine compiled`` on a mission the compiled core does not implement (the UnsupportedError line).
    """
    if engine == "python":
        return Choice("python", "asked for")
    from auv_sync_ros.core import fast

    try:
        for c in controllers:
            fast.check_supported(scenario, c)
    except UnsupportedError as exc:
        if engine == "compiled":
            raise ConfigError("--engine compiled", f"{exc}; use --engine python") from None
        return Choice("python", f"auto: {exc}")
    if engine == "compiled":
        return Choice("compiled", "asked for")
    python_s = PYTHON_S_PER_MISSION_S * scenario.duration * len(controllers)
    if not fast.cache_is_warm(controllers):
        return Choice("python", "auto: the compiled core's cache is cold (a compile takes ~1 min; "
                      "--engine compiled builds it once)")  # fmt: skip
    if python_s <= WARM_LOAD_S:
        return Choice("python", f"auto: ~{python_s:.1f} s of Python missions, less than the "
                      f"~{WARM_LOAD_S:.0f} s load of the compiled core")  # fmt: skip
    return Choice("compiled", f"auto: cache warm, ~{python_s:.0f} s of Python missions")


class Engine:
    """Runs missions on the chosen engine and reports, once, which ran and whether it compiled."""

    def __init__(self, choice: Choice, prog: str) -> None:
        self.choice = choice
        self.prog = prog
        self._first = True

    def simulate(
        self, scenario: Scenario, controller: str, progress: Progress | None = None
    ) -> tuple[Trajectory, float]:
        """One mission and its wall time (s); the compiled engine's first mission includes its
        compile or load, which the report line gives separately."""
        if self.choice.engine == "python":
            from auv_sync_ros.core import timed_simulate

            if self._first:
                print(f"{self.prog}: engine python ({self.choice.reason})", file=sys.stderr)
                self._first = False
            return timed_simulate(scenario, controller, progress)
        from auv_sync_ros.core import fast

        before = fast.compiles_seen()
        t0 = time.perf_counter()
        traj = fast.simulate_fast(scenario, controller)
        wall = time.perf_counter() - t0
        compiled = fast.compiles_seen() - before
        if compiled:
            fast.note_warm(controller)
        if self._first or compiled:
            how = (f"compiled now ({compiled} functions), {wall:.1f} s; later runs load it from the cache"
                   if compiled else f"loaded from the cache, {wall:.1f} s for the first mission")
            print(f"{self.prog}: engine compiled ({self.choice.reason}; {controller}: {how})",
                  file=sys.stderr)
            self._first = False
        return traj, wall
