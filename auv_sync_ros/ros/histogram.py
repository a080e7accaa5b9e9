"""Streaming statistics of durations in fixed memory: the nodes' timing figures over any mission.

A node that kept every period and latency grew by ~90 bytes a sample (0.8 GB a day at 100 Hz);
:class:`DurationHistogram` holds a fixed ~560 KB whatever the length: 1-us bins up to 65.536 ms
(so p50/p99 of a 10-ms period or a sub-ms latency are within 0.5 us of the exact percentile),
then bins 0.27 % wide up to about 19 h; the count, minimum and maximum are exact. A jitter
(``|period - median|``, :meth:`DurationHistogram.folded`) is folded bin by bin, so its resolution
is the period's bin: 1 us for periods below 65 ms (at dt = 10 ms: rtf >= 0.16), 0.27 % above.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

LINEAR_BIN_NS = 1_000
"""Width of the fine bins (ns)."""
LINEAR_BINS = 65_536
"""Fine bins: [0, 65.536 ms)."""
LOG_SUB = 256
"""Coarse bins per octave above the fine range (each 2^(1/256) - 1 = 0.27 % wide)."""
LOG_OCTAVES = 20
"""Octaves above the fine range (to 65.536 ms x 2^20, about 19 h); beyond, the last bin."""
_LINEAR_END = LINEAR_BIN_NS * LINEAR_BINS


def _centers() -> np.ndarray:
    fine = np.arange(LINEAR_BINS + 1, dtype=float) * LINEAR_BIN_NS
    coarse = _LINEAR_END * 2.0 ** (np.arange(1, LOG_SUB * LOG_OCTAVES + 1) / LOG_SUB)
    edges = np.concatenate([fine, coarse])
    return (edges[:-1] + edges[1:]) / 2.0


_CENTERS = _centers()


class DurationHistogram:
    """Durations (ns) binned as they come; percentiles at the end (see the module docstring)."""

    __slots__ = ("counts", "max", "min", "n")

    def __init__(self) -> None:
        self.counts = array("q", bytes(8 * (LINEAR_BINS + LOG_SUB * LOG_OCTAVES)))
        self.n = 0
        self.min = math.inf
        self.max = -math.inf

    def add(self, ns: float) -> None:
        """Count one duration (negative ones count as 0)."""
        v = ns if ns > 0 else 0
        self._count(v, 1)
        self.max = max(self.max, v)
        self.min = min(self.min, v)

    def _count(self, v: float, k: int) -> None:
        if v < _LINEAR_END:
            self.counts[int(v) // LINEAR_BIN_NS] += k
        else:
            i = int(math.log2(v / _LINEAR_END) * LOG_SUB)
            self.counts[LINEAR_BINS + min(i, LOG_SUB * LOG_OCTAVES - 1)] += k
        self.n += k

    def quantile(self, q: float) -> float:
        """The ``q``-quantile (0..1) in ns: the centre of the bin holding the sample of rank
        ``floor(q (n - 1))``, clipped to [min, max]; NaN without data."""
        if self.n == 0:
            return math.nan
        cum = np.cumsum(np.frombuffer(self.counts, dtype=np.int64))
        i = int(np.searchsorted(cum, math.floor(q * (self.n - 1)), side="right"))
        return float(min(max(_CENTERS[i], self.min), self.max))

    def folded(self, center_ns: float) -> DurationHistogram:
        """The histogram of ``|duration - center_ns|`` (the jitter around a period), bin by bin."""
        out = DurationHistogram()
        counts = np.frombuffer(self.counts, dtype=np.int64)
        used = np.nonzero(counts)[0]
        for value, k in zip(np.abs(_CENTERS[used] - center_ns), counts[used], strict=True):
            out._count(float(value), int(k))
        if self.n:
            # Exact extremes: the farthest sample is the smallest or the largest.
            out.max = max(abs(self.max - center_ns), abs(self.min - center_ns))
            out.min = 0.0 if self.min <= center_ns <= self.max else min(
                abs(self.max - center_ns), abs(self.min - center_ns))
        return out

    def summary_ms(self) -> dict[str, float]:
        """``{"n", "p50", "p99", "max"}`` in ms (empty for no data), as the stats line reports it."""
        if self.n == 0:
            return {}
        return {"n": self.n, "p50": self.quantile(0.50) * 1e-6, "p99": self.quantile(0.99) * 1e-6,
                "max": self.max * 1e-6}  # fmt: skip
