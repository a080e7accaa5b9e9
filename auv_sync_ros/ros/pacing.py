"""Pacing of a realtime controller's outputs: each sample's command at a steady phase of the sample clock.

In realtime the controller's command for the sample stamped t_k is ready two process hops after
``/clock`` reached t_k (clock -> plants -> controller); published then, its period carries the
variation of both hops, twice the jitter of a bare timer (docs/performance.md). A realtime controller
(ros2_control's controller_manager, an autopilot) writes on its own fixed-rate clock instead, so its
output's period is its timer's. Here the command is still computed as soon as the pair of states is
in (the same core step; nothing about which states it uses changes) and is then held until a
deadline on the monotonic clock, phase-locked to the samples:

    offset_k   = ready_k - (t_k - t_first) / rtf        (monotonic ns, t in ns of ROS time)
    O_k        = min(offset_j, the last ``window`` samples j <= k)
    deadline_k = O_k + (t_k - t_first) / rtf + hold

so the deadlines are ``dt / rtf`` apart whatever the hops did, ``hold`` after the earliest any recent
sample's command was ready; a command ready after its deadline goes out at once (counted late). The
minimum only looks at arrivals, so it needs no shared clock with the clock node (another host's
clock works too). After a pause the clock resumes with its wall origin shifted: every sample is
then late, and after :data:`RESYNC` consecutive late samples the minimum restarts from them (until
then each command goes out at once, as without pacing).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

from auv_sync_ros.ros.histogram import DurationHistogram

WINDOW = 200
"""Samples the minimum looks back (2 s at 100 Hz): long enough that a stall does not move the phase,
short enough that a slow drift of the hops is followed."""
RESYNC = 10
"""Consecutive late samples after which the phase restarts from them (a pause shifted the origin)."""


class SampleDeadline:
    """``deadline(stamp_ns, ready_ns)``: when the outputs of the sample stamped ``stamp_ns`` go out.

    Parameters
    ----------
    rtf : float
        Real-time factor of the clock: a sample period is ``dt / rtf`` of wall time.
    hold_ns : int
        Delay after the earliest recent ready time, ns of the monotonic clock (> 0).
    window : int
        Samples the minimum of the offsets looks back.
    """

    def __init__(self, rtf: float, hold_ns: int, window: int = WINDOW) -> None:
        if not rtf > 0 or hold_ns <= 0 or window < 1:
            raise ValueError(f"rtf > 0, hold_ns > 0, window >= 1 required, got {rtf}, {hold_ns}, {window}")
        self.rtf = rtf
        self.hold_ns = int(hold_ns)
        self.window = int(window)
        self._first: int | None = None
        self._i = 0
        self._mins: deque[tuple[int, int]] = deque()  # (index, offset), offsets increasing
        self._late: deque[tuple[int, int]] = deque(maxlen=RESYNC)  # the current run of late samples

    def __call__(self, stamp_ns: int, ready_ns: int) -> int:
        if self._first is None:
            self._first = stamp_ns
        # Relative to the first stamp: small numbers, so wall-clock stamps (1.7e18 ns) lose nothing.
        wall = round((stamp_ns - self._first) / self.rtf)
        offset = ready_ns - wall
        if self._mins and offset - self._mins[0][1] > self.hold_ns:
            self._late.append((self._i, offset))
            if len(self._late) == RESYNC:  # the origin moved: the phase from the late run
                self._mins.clear()
                for i, o in self._late:
                    self._push(i, o)
                self._late.clear()
        else:
            self._late.clear()
        self._push(self._i, offset)
        while self._mins[0][0] <= self._i - self.window:
            self._mins.popleft()
        self._i += 1
        return self._mins[0][1] + wall + self.hold_ns

    def _push(self, i: int, offset: int) -> None:
        while self._mins and self._mins[-1][1] >= offset:
            self._mins.pop()
        self._mins.append((i, offset))


class CommandPacer:
    """A thread that runs each submitted ``send`` at its sample's deadline, in order.

    ``submit`` is called by the executor's thread when a sample's outputs are ready; ``drop`` (a
    suspend: deactivation, disable) discards what is pending and runs ``then`` (its zero wrench)
    under the same lock as every ``send``, so nothing held is published after it.
    ``clock``/``sleep`` are the monotonic clock (ns) and a sleep (s); tests give fake ones.
    """

    def __init__(self, deadline: SampleDeadline, *, clock: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep) -> None:  # fmt: skip
        self.deadline = deadline
        self._clock = clock
        self._sleep = sleep
        self._cv = threading.Condition()
        self._queue: deque[tuple[int, Callable[[], None]]] = deque()
        self._gen = 0
        self._closed = False
        self.sent = 0
        self.late = 0  # ready after its deadline: sent at once
        self.dropped = 0
        # How long after the earliest recent one each sample was ready: the spread the hold must cover.
        self.lag = DurationHistogram()
        self._thread = threading.Thread(target=self._run, name="command_pacer", daemon=True)
        self._thread.start()

    def submit(self, stamp_ns: int, send: Callable[[], None]) -> None:
        """Hold ``send`` (the sample's publications) until the deadline of ``stamp_ns``."""
        ready = self._clock()
        due = self.deadline(stamp_ns, ready)
        self.lag.add(ready - (due - self.deadline.hold_ns))
        with self._cv:
            self._queue.append((due, send))
            self._cv.notify()

    def drop(self, then: Callable[[], None] | None = None) -> None:
        """Discard every pending ``send``; run ``then`` before any later one can run."""
        with self._cv:
            self.dropped += len(self._queue)
            self._queue.clear()
            self._gen += 1
            if then is not None:
                then()

    def close(self) -> None:
        """Send what is still pending at once (a stop loses no computed command) and stop the thread."""
        with self._cv:
            self._closed = True
            while self._queue:
                _, send = self._queue.popleft()
                self.sent += 1
                self.late += 1
                send()
            self._cv.notify()
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                due, _ = self._queue[0]
                gen = self._gen
            delay = due - self._clock()
            if delay > 0:
                self._sleep(delay * 1e-9)
            with self._cv:
                if self._closed:
                    return
                if gen != self._gen or not self._queue:
                    continue  # dropped while it slept
                _, send = self._queue.popleft()
                if delay <= 0:
                    self.late += 1
                self.sent += 1
                send()
