"""How much each benchmark section measures: the full suite and the quick one CI runs."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much each section measures; ``QUICK`` keeps the whole suite under a minute.

    Attributes
    ----------
    step_samples, step_repeats : int
        Mission states per timing pass, and passes (after one warm-up pass).
    offline_runs : int
        Offline missions per controller (the mission length is the scenario's, 200 s).
    lockstep_mission_s, lockstep_runs : float, int
        Simulated length and count of the lockstep graph runs.
    realtime_s : float
        Length of the realtime graph run (s of wall time).
    analyze_mission_s, analyze_runs : float, int
        Length of the recorded mission analysed, and analyses timed.
    ready_timeout_s : float
        How long a graph may take to come up before its rows say why they are not available.
    shared_nominal : bool
        One nominal lockstep run serves every comparison against it (the old QoS, the link node, the
        estimators) instead of one run beside each: with one run per comparison there is no
        alternation to keep, and each lockstep graph costs seconds to start.
    """

    step_samples: int
    step_repeats: int
    offline_runs: int
    lockstep_mission_s: float
    lockstep_runs: int
    realtime_s: float
    analyze_mission_s: float
    analyze_runs: int
    ready_timeout_s: float
    quick: bool
    shared_nominal: bool = False


FULL = Budget(step_samples=2000, step_repeats=20, offline_runs=5, lockstep_mission_s=200.0, lockstep_runs=3,
              realtime_s=60.0, analyze_mission_s=200.0, analyze_runs=3, ready_timeout_s=60.0, quick=False)
QUICK = Budget(step_samples=400, step_repeats=5, offline_runs=1, lockstep_mission_s=20.0, lockstep_runs=1,
               realtime_s=4.0, analyze_mission_s=10.0, analyze_runs=1, ready_timeout_s=20.0, quick=True,
               shared_nominal=True)
