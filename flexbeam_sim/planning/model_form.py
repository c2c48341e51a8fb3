"""
What the linear beam leaves out: its own error against a geometrically exact beam.

The package's beam is linear (small deflections, centrifugal stiffening as
a term of the spin).  A geometrically exact beam (converged Exudyn ANCF,
run by `benchmarks.exact_reference` in a peer's own venv) differs from it
by an amount that grows with the deflection: foreshortening, the coupling
of stretch and bending, the exact rotation of the section.

`REFERENCE_MANEUVERS` is the one list of maneuvers both the reference and
the study (tools/study.py) run; the study writes, per maneuver, the largest
tip gap between the converged linear model and the reference, with the
peak tip deflection as a fraction of the length, to config/model_form.csv.
`linear_model_error(amplitude)` interpolates that table; `deflection_for`
inverts it (the deflection past which the linear model's error exceeds a
target), for the accuracy target's message and the node's diagnostics.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
import math
from pathlib import Path

from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.paths import config_dir
import numpy as np

TABLE = 'model_form.csv'
THESIS_TE = 4.9807     # s, the thesis pulse's final time (cancels the first mode)
RAMP = 0.05            # s, the smooth pulses' half-cosine ramps


@dataclass(frozen=True)
class ReferenceManeuver:
    """A prescribed hub maneuver of the thesis beam, in seconds and radians."""

    name: str
    angle: float           # rad turned
    final_time: float      # s
    ramp: float            # s; 0 for the rectangular pulse (rate jumps)
    end: float             # s observed

    def profile(self, time_scale: float = 1.0):
        """Give the hub profile in time units of `time_scale` s (1: seconds)."""
        te = self.final_time / time_scale
        if self.ramp == 0.0:
            return rectangular_pulse(self.angle / te, te)
        return SmoothedPulse(self.angle, te, self.ramp / time_scale)


# the amplitude ladder: the peers' smooth 90 degrees, its tenth and third, a
# rectangular pulse, and the same turn in 4/6 of the time (the first mode cancelled
# at k = 4 instead of 6: the tip near the 10 % validity limit)
REFERENCE_MANEUVERS = {
    'rectangular': ReferenceManeuver('rectangular', math.pi / 2, THESIS_TE, 0.0, 1.2 * THESIS_TE),
    'smooth': ReferenceManeuver('smooth', math.pi / 2, THESIS_TE, RAMP, 8.0),
    'smooth-9deg': ReferenceManeuver('smooth-9deg', math.pi / 20, THESIS_TE, RAMP, 8.0),
    'smooth-30deg': ReferenceManeuver('smooth-30deg', math.pi / 6, THESIS_TE, RAMP, 8.0),
    'fast': ReferenceManeuver('fast', math.pi / 2, THESIS_TE * 4 / 6, RAMP, 8.0),
}


class ModelFormError(ValueError):
    """The model-form table cannot be read."""


@lru_cache(maxsize=8)
def table(path: Path | None = None, column: str = 'gap_rms') -> tuple:
    """
    Give ((amplitude, gap), ...) sorted by amplitude, from config/model_form.csv.

    amplitude: the peak tip deflection over the length; gap: the RMS
    (column 'gap_rms', as the accuracy target's tip error is judged) or the
    largest ('gap_max') tip difference from the geometrically exact
    reference, over that peak.
    """
    path = Path(path) if path else config_dir() / TABLE
    try:
        with open(path, newline='') as f:
            rows = [(float(r['amplitude']), float(r[column])) for r in csv.DictReader(f)]
    except (OSError, KeyError, ValueError) as err:
        raise ModelFormError(f'model-form table {path} cannot be read ({err}); run '
                             'python -m flexbeam_sim.tools.study to write it') from None
    if not rows:
        raise ModelFormError(f'model-form table {path} has no rows')
    return tuple(sorted(rows))


def linear_model_error(amplitude: float, rows: tuple | None = None) -> float:
    """
    Give the linear model's own RMS tip error (over the peak) at a peak deflection `amplitude` / L.

    By the RMS column of the table unless `rows` (e.g. table(column='gap_max')) are given.

    Interpolated through the measured rows; beyond the largest, the gap
    grows in proportion to the amplitude (the missing terms are one power of
    the deflection above the linear ones); below the smallest, likewise
    toward zero.
    """
    rows = rows or table()
    a = np.array([r[0] for r in rows])
    g = np.array([r[1] for r in rows])
    x = abs(float(amplitude))
    if x <= a[0]:
        return float(g[0] * x / a[0])
    if x >= a[-1]:
        return float(g[-1] * x / a[-1])
    return float(np.interp(x, a, g))


def deflection_for(error: float, rows: tuple | None = None) -> float:
    """Give the tip deflection / L past which the linear model's own error exceeds `error`."""
    rows = rows or table()
    a = np.array([0.0] + [r[0] for r in rows])
    g = np.maximum.accumulate(np.array([0.0] + [r[1] for r in rows]))
    if error >= g[-1]:
        return float(a[-1] * error / g[-1])
    return float(np.interp(error, g, a))
