"""Pick the grid and step from an accuracy target, by the measured cost model.

The accuracy-against-cost study (`python -m flexbeam_sim.tools.study`) measures,
for each method and (N, Δt), the RMS tip-deflection error against the exact
solution on the thesis pulse and on a smoothed one, and the wall time per
simulated second; it writes that table to config/accuracy_cost.csv.  Given
a target ("tip deflection within 1 %"), `choose` returns the cheapest
measured configuration whose error on both maneuvers is within it.  The
costs are this machine's, at the time of the study.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from flexbeam_sim.paths import config_dir

COST_MODEL_NAME = 'accuracy_cost.csv'


class AccuracyError(ValueError):
    """No measured configuration meets the target; the message says what can."""


@dataclass(frozen=True)
class Choice:
    method: str
    grid_points: int
    time_step: float               # s
    expected_error: float          # RMS tip error / peak, the worse of the two maneuvers
    wall_per_simulated_second: float

    @property
    def real_time_factor(self) -> float:
        return 1.0 / self.wall_per_simulated_second

    def describe(self, target: float) -> str:
        return (f'accuracy target {target:.3g} (RMS tip deflection / peak): picked N = {self.grid_points}, '
                f'dt = {self.time_step * 1e3:.4g} ms ({self.method}); expected error {self.expected_error:.2%}, '
                f'expected cost {self.wall_per_simulated_second * 1e3:.3g} ms of wall time per simulated '
                f'second ({self.real_time_factor:.0f}x real time, as measured by the study)')


def load_cost_model(path: Path | None = None) -> list[dict]:
    path = Path(path) if path else config_dir() / COST_MODEL_NAME
    try:
        with open(path, newline='') as f:
            return list(csv.DictReader(f))
    except OSError as err:
        raise AccuracyError(f'cost model {path} cannot be read ({err.strerror}); '
                            'run python -m flexbeam_sim.tools.study to measure it') from None


def choose(target: float, method: str = 'fd', rows: list[dict] | None = None) -> Choice:
    if not 0.0 < target < 1.0:
        raise AccuracyError(f'accuracy target must be a fraction in (0, 1), got {target!r}')
    rows = load_cost_model() if rows is None else rows
    # one configuration per (N, steps per te), judged by its worse maneuver
    configs: dict[tuple, list[dict]] = {}
    for row in rows:
        if row['method'] == method and row['grid_points']:
            configs.setdefault((int(row['grid_points']), int(row['steps_per_te'])), []).append(row)
    candidates = [Choice(method, n, float(group[0]['dt_ms']) * 1e-3,
                         max(float(r['tip_rms_rel']) for r in group),
                         max(float(r['wall_s_per_simulated_s']) for r in group))
                  for (n, _), group in configs.items()]
    if not candidates:
        raise AccuracyError(f'the cost model has no measurements for method {method!r}')
    meeting = [c for c in candidates if c.expected_error <= target]
    if not meeting:
        best = min(candidates, key=lambda c: c.expected_error)
        raise AccuracyError(
            f'no measured configuration of method {method!r} reaches {target:.3g}; the most accurate '
            f'measured is N = {best.grid_points}, dt = {best.time_step * 1e3:.4g} ms with '
            f'{best.expected_error:.2%}')
    return min(meeting, key=lambda c: (c.wall_per_simulated_second, c.expected_error))
