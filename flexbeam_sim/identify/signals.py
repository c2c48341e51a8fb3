"""
A recording as the fit sees it: signals as arrays, commands as a list.

No ROS here: bag/signals.py fills these from an MCAP file, a test may fill
them by hand.  Times are seconds from the recording's time 0 (the
simulation's start for a `sim` recording, the first message otherwise);
the arm is taken to be at rest at time 0.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field

import numpy as np

# signal name -> (unit, what it is); 'tip' is in the unit of its meaning (TIP_MEANINGS)
SIGNALS = {
    'hub_angle': ('rad', 'hub angle (joint_states position)'),
    'hub_rate': ('rad/s', 'hub rate (joint_states velocity)'),
    'hub_torque': ('N m', 'hub torque (joint_states effort)'),
    'tip': ('', 'the tip signal'),
}
# what the tip signal measures -> (unit, description)
TIP_MEANINGS = {
    'deflection': ('m', 'tip deflection'),
    'strain': ('1', 'bending strain at the root surface (a strain gauge)'),
    'acceleration': ('m/s^2', 'transverse tip acceleration (an accelerometer)'),
}


class IdentifyError(ValueError):
    """A recording or a start scene the fit cannot use; the message says why and what to do."""


@dataclass(frozen=True)
class Series:
    """One recorded signal: its samples in time order."""

    name: str           # a key of SIGNALS
    topic: str          # where it was recorded
    t: np.ndarray       # s
    y: np.ndarray

    def unit(self, tip_meaning: str = 'deflection') -> str:
        return TIP_MEANINGS[tip_meaning][0] if self.name == 'tip' else SIGNALS[self.name][0]


@dataclass(frozen=True)
class Command:
    """A command the arm took: at time t (s), of a kind the engine takes (sim/engine.py)."""

    t: float
    kind: str           # 'velocity', 'torque', 'trajectory' or 'reset'
    value: object       # the rate, the torque, or the trajectory message (read field by field)
    stamp_ns: int = 0   # a trajectory's start on the recording's clock (0 = at once)
    end: float = 0.0    # s: when the motion it starts is over (a trajectory's last point)


@dataclass
class Recording:
    source: str
    signals: dict                     # name -> Series
    commands: list = field(default_factory=list)
    tip_meaning: str = 'deflection'
    time_step: float | None = None    # the model step of a `sim` recording, s
    grid_points: int | None = None
    method: str | None = None
    notes: list = field(default_factory=list)   # what the reader noticed

    @property
    def end(self) -> float:
        return max(float(s.t[-1]) for s in self.signals.values())

    def maneuver_end(self) -> float:
        """Give the time the last command's motion is over (0 with no commands)."""
        return max((max(c.t, c.end) for c in self.commands), default=0.0)


def sample_period(series: Series) -> float:
    """Give the usual time between samples (the median gap)."""
    return float(np.median(np.diff(series.t)))


def gaps(series: Series, factor: float = 1.5) -> tuple[int, list]:
    """
    Count the samples missing from a signal, and where.

    A gap longer than `factor` sample periods holds round(gap / period) - 1
    missing samples.  Returns (missing, [(time, gap length)]).
    """
    period = sample_period(series)
    steps = np.diff(series.t)
    where = np.nonzero(steps > factor * period)[0]
    missing = int(sum(round(steps[i] / period) - 1 for i in where))
    return missing, [(float(series.t[i]), float(steps[i])) for i in where]


def new_samples(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Keep the samples of a sample-and-hold stream where a new value arrives.

    A sensor read slower than it is published repeats each value; with noise
    two real samples are never equal, so the repeats are the hold.  Used
    only when most values repeat (a held stream), else returned unchanged.
    """
    changed = np.concatenate([[True], np.diff(y) != 0.0])
    if changed.mean() > 0.7:
        return t, y
    return t[changed], y[changed]
