"""
Hub motion profiles: what the hub does over time.

A profile gives the hub angle, its rate, the smooth part of its
acceleration, the instants where the rate jumps, and the breakpoints
between which it is either steady (constant rate) or smooth.  The modal solution
uses rate, acceleration and jumps; the finite-difference scheme samples the
angle only, at the step times: its second difference is the exact
step-average of the acceleration, so a jump between two steps is shared
between them in proportion to where it falls.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np


@dataclass(frozen=True)
class VelocitySteps:
    """
    Piecewise-constant hub rate.

    The rate is rates[i] on [times[i], times[i+1]), zero before times[0] and
    rates[-1] after times[-1].  A rectangular pulse is
    VelocitySteps((0, te), (rate, 0)).
    """

    times: tuple
    rates: tuple

    def __post_init__(self):
        if len(self.times) != len(self.rates) or not self.times:
            raise ValueError('times and rates must be non-empty and of equal length')
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f'times must increase strictly, got {self.times}')
        if not all(math.isfinite(v) for v in (*self.times, *self.rates)):
            raise ValueError('times and rates must be finite')

    def velocity(self, t):
        t = np.asarray(t, dtype=float)
        knots, rates, _ = self._knots
        i = np.searchsorted(knots, t, side='right') - 1
        rates = np.concatenate([[0.0], rates])
        return rates[i + 1] if t.ndim else float(rates[i + 1])

    def acceleration(self, t):
        return np.zeros_like(np.asarray(t, dtype=float)) if np.ndim(t) else 0.0

    def breakpoints(self):
        """Return the times where the rate jumps or changes character."""
        return list(self.times)

    def steady(self, t) -> bool:
        """Constant rate, no acceleration around t (between breakpoints)."""
        return True

    def jumps(self):
        previous = (0.0,) + tuple(self.rates[:-1])
        return [(t, r - p) for t, r, p in zip(self.times, self.rates, previous) if r != p]

    @cached_property
    def _knots(self):
        """(knots, rates, angle at each knot) as arrays, built once: a staircase has thousands."""
        knots = np.asarray(self.times, dtype=float)
        rates = np.asarray(self.rates, dtype=float)
        return knots, rates, np.concatenate([[0.0], np.cumsum(rates[:-1] * np.diff(knots))])

    def angle(self, t):
        t = np.asarray(t, dtype=float)
        knots, rates, angle_at_knots = self._knots
        i = np.clip(np.searchsorted(knots, t, side='right') - 1, 0, None)
        result = np.where(t < knots[0], 0.0, angle_at_knots[i] + rates[i] * (t - knots[i]))
        return result if t.ndim else float(result)


def rectangular_pulse(rate: float, final_time: float) -> VelocitySteps:
    """Return the thesis's maneuver: `rate` for 0 <= t < final_time, then rest."""
    if not final_time > 0.0:
        raise ValueError(f'final time must be positive, got {final_time}')
    return VelocitySteps((0.0, final_time), (rate, 0.0))


@dataclass(frozen=True)
class SmoothedPulse:
    """
    A rectangular pulse whose edges are half-cosine ramps of length `ramp`.

    It turns the hub through the same `total_angle` in `final_time`.
    """

    total_angle: float
    final_time: float
    ramp: float

    def __post_init__(self):
        if not 0.0 < self.ramp <= 0.5 * self.final_time:
            raise ValueError(f'ramp must be in (0, final_time/2], got {self.ramp}')

    @property
    def rate(self) -> float:
        return self.total_angle / (self.final_time - self.ramp)

    def _shape(self, t):
        """Rate as a fraction of full rate, and its time derivative."""
        t = np.asarray(t, dtype=float)
        r, te = self.ramp, self.final_time
        w = math.pi / r
        up = np.clip(t, 0.0, r)
        down = np.clip(t - (te - r), 0.0, r)
        s = 0.5 * (1 - np.cos(w * up)) - 0.5 * (1 - np.cos(w * down))
        ds = np.where((t > 0) & (t < r), 0.5 * w * np.sin(w * up), 0.0) \
            - np.where((t > te - r) & (t < te), 0.5 * w * np.sin(w * down), 0.0)
        return s, ds

    def velocity(self, t):
        s, _ = self._shape(t)
        return self.rate * s if np.ndim(t) else float(self.rate * s)

    def acceleration(self, t):
        _, ds = self._shape(t)
        return self.rate * ds if np.ndim(t) else float(self.rate * ds)

    def jumps(self):
        return []

    def breakpoints(self):
        r, te = self.ramp, self.final_time
        return [0.0, r, te - r, te]

    def steady(self, t) -> bool:
        r, te = self.ramp, self.final_time
        return not (0.0 < t < r or te - r < t < te)

    def angle(self, t):
        t = np.asarray(t, dtype=float)
        r, te, w = self.ramp, self.final_time, math.pi / self.ramp
        up = np.clip(t, 0.0, r)
        flat = np.clip(t - r, 0.0, te - 2 * r)
        down = np.clip(t - (te - r), 0.0, r)
        ramp_up = 0.5 * up - 0.5 * np.sin(w * up) / w
        ramp_down = 0.5 * down + 0.5 * np.sin(w * down) / w
        result = self.rate * (ramp_up + flat + ramp_down)
        return result if t.ndim else float(result)
