"""A dependency-free progress bar on stderr for long runs (simulate, compare, launch).

On a terminal it redraws one line; elsewhere (CI logs, pipes) it prints a line every 10 % once a
run has taken 2 s, so logs stay short.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``bar(k, n, extra="")`` reports k of n done; ``close()`` ends the line."""

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._t0 = time.monotonic()
        self._last_decile = -1
        self._last_draw = 0.0

    def __call__(self, k: int, n: int, extra: str = "") -> None:
        frac = 1.0 if n <= 0 else min(max(k / n, 0.0), 1.0)
        elapsed = time.monotonic() - self._t0
        if self.tty:
            now = time.monotonic()
            if now - self._last_draw < 0.1 and frac < 1.0:
                return
            self._last_draw = now
            filled = int(frac * self.width)
            bar = "#" * filled + "-" * (self.width - filled)
            self.stream.write(f"\r{self.label} [{bar}] {frac * 100:5.1f}% {elapsed:6.1f}s {extra}\x1b[K")
        else:
            decile = int(frac * 10)
            # Short runs stay silent in logs: only runs past 2 s report their deciles.
            if decile == self._last_decile or (elapsed < 2.0 and self._last_decile < 0):
                return
            self._last_decile = decile
            self.stream.write(f"{self.label}: {frac * 100:3.0f}% ({elapsed:.1f} s) {extra}\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
