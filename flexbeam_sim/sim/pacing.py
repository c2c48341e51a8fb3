"""
Pacing the simulation against the wall clock, and how well the pace is kept.

No ROS here: the `sim` node asks a `Pacer` how many model steps are due at
each timer tick and tells it where the batch ended; the pacer keeps the
real-time statistics that the node's diagnostics report.

With a real-time factor k > 0 the simulation time requested at wall time w
is ``anchor_sim + k (w - anchor_wall)``.  The anchor moves (`reanchor`) when
the pace changes (a new factor, a pause, a hold, a reset) so that no
backlog accrues while the simulation is not meant to run; it does not move
for other changes, nor when a rebuilt model is swapped in (sim/rebuild.py),
so a step loop that stalled shows as lag, overruns or a dropped backlog, and
as `stall`, the longest wall time between two batches over a window.  A
batch that ends more than MAX_LAG wall seconds behind drops its backlog
instead of bursting to catch up, and counts the simulation time it dropped.  With k = 0
every call is due as many steps as the batch budget allows.
"""
from __future__ import annotations

import math
import sys
import time

BATCH_BUDGET = 0.02     # s of wall time per stepping batch: bounds command and service latency
MAX_LAG = 0.5           # s of wall time behind the requested pace before the backlog is dropped
FAST_PERIOD = 1e-3      # s, stepping timer when running as fast as possible
SLOWEST_PERIOD = 0.02   # s, the stepping timer never waits longer than this


def timer_period(factor: float, publish_period: float) -> float:
    """Wall seconds between stepping batches: one publication per batch, within bounds."""
    if factor == 0:
        return FAST_PERIOD
    return min(max(publish_period / factor, FAST_PERIOD), SLOWEST_PERIOD)


def next_publication(t: float, period: float) -> float:
    """First multiple of `period` after simulation time t (t itself counts as past)."""
    return (math.floor(t / period + 1e-6) + 1) * period


class Pacer:
    """
    Steps due against the wall clock, and the statistics of keeping up.

    `clock` is the wall clock in seconds (monotonic); tests pass their own.
    """

    def __init__(self, clock=time.perf_counter):
        self._clock = clock
        self.lag = 0.0          # simulation seconds behind the requested pace after a batch
        self.overruns = 0       # batches that ended at least one step behind
        self.slips = 0          # backlogs dropped
        self.dropped = 0.0      # simulation seconds dropped in all
        self.achieved = 0.0     # simulation seconds per wall second over the last window
        self.stall = 0.0        # wall s, the longest wait between two batches over the last window
        self._stall = 0.0       # the same over the window still open
        self._last_due = clock()
        self._anchor = (clock(), 0.0)
        self._window = (clock(), 0.0)
        self._target = 0.0

    def reanchor(self, sim_time: float) -> None:
        """Pace from here: the requested factor applies to wall time from now on."""
        now = self._clock()
        self._anchor = (now, sim_time)
        self._last_due = now      # a hold is not a stall
        self.lag = 0.0

    def due(self, sim_time: float, time_step: float, factor: float, stop_time: float) -> int:
        """Model steps to take now: up to the requested pace, never past stop_time (0 = none)."""
        due = sys.maxsize
        now = self._clock()
        self._stall = max(self._stall, now - self._last_due)
        self._last_due = now
        if factor > 0:
            self._target = self._anchor[1] + factor * (now - self._anchor[0])
            due = int((self._target - sim_time) / time_step + 1e-6)
        if stop_time > 0:
            until_stop = int((stop_time - sim_time) / time_step + 1e-6)
            if until_stop <= 0:
                self.reanchor(sim_time)     # paused: no backlog accrues
                return 0
            due = min(due, until_stop)
        return max(due, 0)

    def settle(self, sim_time: float, time_step: float, factor: float) -> float:
        """Note where a batch ended; the simulation seconds dropped (0 if none)."""
        if factor <= 0:
            return 0.0
        self.lag = max(0.0, self._target - sim_time)
        if self.lag >= time_step:
            self.overruns += 1
        if self.lag <= MAX_LAG * factor:
            return 0.0
        dropped = self.lag
        self.dropped += dropped
        self.slips += 1
        self.reanchor(sim_time)
        return dropped

    def window(self, sim_time: float) -> float:
        """Close the statistics window: the achieved factor since the last call."""
        wall = self._clock()
        span = wall - self._window[0]
        if span > 0:
            self.achieved = (sim_time - self._window[1]) / span
        self._window = (wall, sim_time)
        self.stall, self._stall = self._stall, 0.0
        return self.achieved
