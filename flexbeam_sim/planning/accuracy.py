"""
Pick the method, grid and step from an accuracy target, for the scene at hand.

The target bounds two errors, at every hub rate the scene may spin at:

- the RMS error of the tip deflection over a horizon (seconds of simulated
  motion), relative to the tip's peak, after a jump in hub rate;
- the relative error of the first natural frequency (more exactly: of the
  modes that carry the tip, each weighed by its share of the tip's motion).

Most of the tip error a simulation of the beam shows is the phase of its
modes: mode j, stepped at a relative frequency error e_j, drifts by
w_j t e_j, so over a horizon T it leaves a tip error of RMS
a_j sqrt(1 - sinc(w_j T e_j)) (a_j its share of the tip's motion; sinc
x = sin x / x), which is a_j w_j T e_j / sqrt(6) while small and a_j once
the mode is out of phase.  The modes are independent, so their errors add
in quadrature.  Both errors take the model's frequencies as it steps them
(its grid's error and its time scheme's together).

For the scene it is given, `choose`:

1. takes the scene's spin range: 0 to the largest accepted hub rate (with
   no centrifugal stiffening, at most CRITICAL_FRACTION of the first
   natural frequency, beyond which the linear beam has no bounded motion);
2. computes a converged reference of the scene's own frequencies there
   (the default FD method on two fine grids, Richardson-extrapolated at
   its second order), and how much each mode moves the tip when the hub's
   rate jumps (the node holds rate commands, so every command is a jump);
3. asks each candidate model (every method in methods.METHODS that models
   the scene, on a ladder of grids and steps) for its own frequencies
   (base.ArmModel.step_frequency), and from their errors the frequency
   error and the tip error over the horizon above;
4. keeps the cheapest that meets the target, by the measured wall time of
   a step of each method and grid (config/step_cost.csv, written by
   `python -m flexbeam_sim.benchmarks.step_cost`; a table, not a timing
   taken now, so that the pick is the same in every run and a
   resimulation rebuilds the same model); `Choice.describe` says what it
   picked and what it expects.

Method-agnostic: a new method in methods.METHODS is a candidate as soon as
it is registered.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from dataclasses import replace
from functools import lru_cache
import math
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.scene import Scene
from flexbeam_sim.paths import config_dir
import numpy as np

GRIDS = (8, 10, 14, 20, 28, 40, 56, 80, 112, 160, 224)
TIME_STEPS = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)      # s
MODES = 4                 # the modes whose frequency error is judged
TIP_MODES = 8             # the modes whose phase drift makes the tip error
DEFAULT_HORIZON = 6.0     # s, the thesis pulse as it is observed (to 1.2 te)
SPIN_SAMPLES = 3          # rates from 0 to the top of the spin range
CRITICAL_FRACTION = 0.5   # of the first frequency, the top of an unstiffened scene's range
REFERENCE_GRIDS = (160, 320)
REFERENCE_METHOD = 'fd-staggered'
COST_TABLE = 'step_cost.csv'
# What the linear beam leaves out (large deflections), as measured in issue 25: converged
# Exudyn ANCF (a geometrically exact beam) against the converged stiffened linear model on
# docs/peers' smooth maneuver, largest tip difference over the peak, at the maneuver's peak
# hub rate (rad/s) and at a tenth of its angle.  (rate, gap) pairs; an estimate, not a model.
MODEL_FORM_GAPS = ((0.1 * (math.pi / 2) / (4.9807 - 0.05), 0.00076),
                   ((math.pi / 2) / (4.9807 - 0.05), 0.0045))
MODEL_FORM_SOURCE = ("issue 25's Exudyn ANCF comparison on docs/peers' maneuver: 0.45 % at "
                     '90 deg, 0.076 % at 9 deg')
# the power of N a method's step cost grows with: banded steps 1; hermite-exact's
# held step is a dense product of the whole grid's flow, fitted best by N^3 over
# GRIDS (docs/numerics.md, "Exact held stretches")
COST_POWER = {'hermite-exact': 3}


class AccuracyError(ValueError):
    """No candidate meets the target; the message says what can be had."""


@dataclass(frozen=True)
class Choice:
    """What the target picked for a scene, and what it expects of it."""

    method: str
    grid_points: int
    time_step: float               # s
    expected_error: float          # largest weighted relative frequency error
    worst_mode: int                # where it is largest
    worst_rate: float              # rad/s
    wall_per_simulated_second: float
    scene: str = ''
    top_rate: float = 0.0          # rad/s, the top of the spin range judged
    expected_tip_error: float = 0.0    # RMS over the horizon, relative to the peak
    horizon: float = DEFAULT_HORIZON   # s
    model_form_error: float = 0.0      # what the linear beam leaves out at top_rate (estimate)

    @property
    def real_time_factor(self) -> float:
        return 1.0 / self.wall_per_simulated_second

    def describe(self, target: float) -> str:
        """Say what was picked and what it is expected to give."""
        return (f'accuracy target {target:.3g} (RMS tip deflection error over '
                f'{self.horizon:.3g} s relative to its peak, and first frequency error; hub rate '
                f'0 to {self.top_rate:.4g} rad/s) on scene {self.scene}: '
                f'picked method {self.method}, N = {self.grid_points}, '
                f'dt = {self.time_step * 1e3:.4g} ms; expected tip error '
                f'{self.expected_tip_error:.2%}, frequency error {self.expected_error:.2%} '
                f'(largest at mode {self.worst_mode}, {self.worst_rate:.4g} rad/s), '
                f'expected cost {self.wall_per_simulated_second * 1e3:.3g} ms of wall time per '
                f'simulated second ({self.real_time_factor:.0f}x real time, by {COST_TABLE})'
                + self._model_form(target))

    def _model_form(self, target: float) -> str:
        """Say what the linear beam leaves out at the top rate; warn if it exceeds the target."""
        if self.model_form_error <= 0.0:
            return ''
        text = (f'; the linear beam itself leaves out about {self.model_form_error:.2%} '
                f'(large deflections) at {self.top_rate:.4g} rad/s, estimated from '
                f'{MODEL_FORM_SOURCE}, linear in the hub rate')
        if target < self.model_form_error:
            text += (f'. WARNING: the target {target:.3g} is below it: it is met against the '
                     'linear model, not against the real beam')
        return text


def model_form_error(top_rate: float) -> float:
    """
    Estimate the linear beam's own error (large deflections) at hub rates up to `top_rate`.

    rad/s; straight through MODEL_FORM_GAPS (extrapolated beyond them), at
    least the smaller gap: an estimate from one maneuver, named in the message.
    """
    (r0, g0), (r1, g1) = MODEL_FORM_GAPS
    return max(g0, g0 + (g1 - g0) * (abs(top_rate) - r0) / (r1 - r0))


def spin_range(scene: Scene, max_rate: float) -> np.ndarray:
    """Give the hub rates (nondimensional) at which the scene's frequencies are judged."""
    top = max_rate * scene.beam.time_scale
    if not scene.effects.centrifugal_stiffening:
        first = _reference(scene, 0.0)[0][0]
        top = min(top, CRITICAL_FRACTION * first)
    return np.linspace(0.0, top, SPIN_SAMPLES)


@lru_cache(maxsize=64)
def choose(target: float, scene: Scene, max_rate: float,
           candidates: tuple | None = None, horizon: float = DEFAULT_HORIZON) -> Choice:
    """
    Give the cheapest (method, grid, step) whose expected errors meet `target` in `scene`.

    max_rate (rad/s) is the largest hub rate the scene may spin at (the
    node's max_velocity); candidates are method names (all by default);
    horizon (s) is the span of simulated motion the tip error is judged over.
    """
    if not 0.0 < target < 1.0:
        raise AccuracyError(f'accuracy target must be a fraction in (0, 1), got {target!r}')
    if not 0.0 < horizon < float('inf'):
        raise AccuracyError(f'accuracy horizon must be a positive number of seconds, '
                            f'got {horizon!r}')
    names = tuple(candidates or methods.METHODS)
    costs = step_costs()
    unknown = [m for m in names if m not in methods.METHODS]
    if unknown:
        raise AccuracyError(f'unknown method {unknown[0]!r}; choose from {tuple(methods.METHODS)}')
    if not scene.effects.flexure:
        # a rigid arm has no frequencies to get wrong: the coarsest is exact
        return Choice(names[0], GRIDS[0], TIME_STEPS[0], 0.0, 0, 0.0,
                      _wall(costs, names[0], GRIDS[0], TIME_STEPS[0]), scene.name,
                      horizon=horizon)
    rates = spin_range(scene, max_rate)
    span = horizon / scene.beam.time_scale
    meeting, best = [], None
    for name in names:
        # a finer grid or a shorter step only costs more: for each shorter
        # step, only the grids below the last one found are worth trying
        below = len(GRIDS)
        for dt in TIME_STEPS:
            found = _smallest_grid(scene, name, dt, rates, span, target, below)
            if found is None:
                break
            index, estimate = found
            if best is None or _judged(estimate) < best[0]:
                best = (_judged(estimate), name, GRIDS[index], dt)
            if _judged(estimate) > target:
                continue          # the step's own error is the floor: try a shorter one
            meeting.append((name, GRIDS[index], dt, estimate))
            below = index
    if not meeting:
        if best is None:
            raise AccuracyError(f'none of the methods {names} models scene {scene.name}')
        raise AccuracyError(
            f'no candidate reaches {target:.3g} on scene {scene.name}; the most accurate is '
            f'method {best[1]}, N = {best[2]}, dt = {best[3] * 1e3:.4g} ms with {best[0]:.2%}')
    top = float(rates[-1]) / scene.beam.time_scale
    # the large-deflection beam has what the linear one leaves out
    gap = 0.0 if scene.effects.large_deflection else model_form_error(top)
    choices = [Choice(name, n, dt, err, mode, float(rates[k]) / scene.beam.time_scale,
                      _wall(costs, name, n, dt), scene.name, top, tip, horizon, gap)
               for name, n, dt, (err, mode, k, tip) in meeting]
    return min(choices, key=lambda c: (c.wall_per_simulated_second, c.expected_tip_error))


def _judged(estimate) -> float:
    """Give the larger of an estimate's frequency and tip errors: both must meet the target."""
    return max(estimate[0], estimate[3])


def _smallest_grid(scene, method, dt, rates, span, target, below):
    """
    Give (index, estimate) of the coarsest grid under GRIDS[below] that meets the target.

    Coarse grids first, so the costly eigenproblems are solved only near
    the answer.  If none meets it, the most accurate tried; None if the
    method does not model the scene.
    """
    best = None
    for index in range(below):
        estimate = expected_error(scene, method, GRIDS[index], dt, rates, span)
        if estimate is None:
            return best
        if _judged(estimate) <= target:
            return index, estimate
        if best is not None and estimate[0] > 0.9 * best[1][0] \
                and _judged(estimate) > 0.9 * _judged(best[1]):
            return best           # the time step's error is the floor
        # (the tip error alone may stall while it saturates: every mode out of phase)
        best = (index, estimate)
    return best


def expected_error(scene: Scene, method: str, grid_points: int, time_step: float,
                   rates, span: float) -> tuple | None:
    """
    Give (frequency error, mode, rate index, tip error) of a candidate, or None.

    The largest weighted frequency error over the first MODES modes and
    where it is; the largest RMS tip error over `span` (nondimensional
    time) relative to the peak, over the rates.  None if the method does
    not model the scene.
    """
    model = _model(scene, method, grid_points, time_step)
    if model is None:
        return None
    worst, tip = (0.0, 1, 0), 0.0
    for k, rate in enumerate(rates):
        reference, weight = _reference(scene, float(rate))
        own = np.zeros(len(reference))
        frequencies = model.step_frequencies(len(reference), float(rate))
        own[: len(frequencies)] = frequencies     # a grid too coarse to have a mode: 0
        relative = np.abs(own / reference - 1.0)
        for mode in range(1, MODES + 1):
            error = weight[mode - 1] * relative[mode - 1]
            if error > worst[0]:
                worst = (error, mode, k)
        tip = max(tip, tip_error(reference, weight, relative, span))
    return worst + (tip,)


def tip_error(reference, weight, relative, span: float) -> float:
    """
    Give the RMS tip error over `span` from the modes' frequency errors, relative to the peak.

    Mode j, excited at the start with amplitude weight[j] (the first
    mode's is 1, a lower bound of the peak), drifts in phase by
    reference[j] t relative[j]; the RMS of its error over the span is
    weight[j] sqrt(1 - sinc(reference[j] span relative[j])).  The modes'
    errors add in quadrature.
    """
    drift = np.asarray(reference) * span * np.asarray(relative)
    return float(np.sqrt(np.sum(np.asarray(weight) ** 2 * (1.0 - np.sinc(drift / np.pi)))))


@lru_cache(maxsize=512)
def _model(scene: Scene, method: str, grid_points: int, time_step: float):
    if scene.drive == 'torque' and method in methods.HELD_EXACT:
        return None               # its exact held flow does not drive a torque scene
    try:
        return methods.compile_scene(scene, grid_points, time_step / scene.beam.time_scale, method)
    except ValueError:            # e.g. the thesis's scheme and any effect
        return None


@lru_cache(maxsize=64)
def _reference(scene: Scene, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Give the converged frequencies of the first modes at `rate`, and their weights.

    The weight of a mode is its share of the tip's motion after a jump in
    hub rate, relative to the first mode's (at most 1).
    """
    coarse, fine = (_compiled_reference(scene, n) for n in REFERENCE_GRIDS)
    w_coarse = coarse.natural_frequencies(TIP_MODES, rate)
    w_fine, shapes = fine.modes(TIP_MODES, rate)
    ratio = REFERENCE_GRIDS[1] / REFERENCE_GRIDS[0]
    reference = w_fine + (w_fine - w_coarse) / (ratio ** 2 - 1.0)
    share = np.abs(fine.coupling @ shapes) * np.abs(fine.grid.tip @ shapes[: fine.n_bending])
    share = share / np.maximum(w_fine, 1e-300)
    return reference, np.minimum(share / share[0], 1.0)


@lru_cache(maxsize=16)
def _compiled_reference(scene: Scene, grid_points: int):
    # a large-deflection beam's frequencies are its linearisation's: the linear model's
    linear = replace(scene, effects=replace(scene.effects, large_deflection=False))
    return methods.compile_scene(linear, grid_points, 1.0, REFERENCE_METHOD)


def step_costs(path: Path | None = None) -> dict:
    """
    Give each method's wall seconds of a step as (a, b): a + b N^p for N cells.

    A straight line in N^p (p from COST_POWER, else 1) fitted to the
    measured table, so that the noise of a shared machine does not reorder
    neighbouring grids.
    """
    path = Path(path) if path else config_dir() / COST_TABLE
    try:
        with open(path, newline='') as f:
            rows = list(csv.DictReader(f))
    except OSError as err:
        raise AccuracyError(f'step cost table {path} cannot be read ({err.strerror}); run '
                            'python -m flexbeam_sim.benchmarks.step_cost to measure it') from None
    lines = {}
    for method in {row['method'] for row in rows}:
        n = [int(r['grid_points']) for r in rows if r['method'] == method]
        cost = [float(r['us_per_step']) * 1e-6 for r in rows if r['method'] == method]
        power = COST_POWER.get(method, 1)
        b, a = np.polyfit(np.power(n, power, dtype=float), cost, 1) if len(n) > 1 \
            else (0.0, cost[0])
        lines[method] = (float(a), float(b))
    return lines


def _wall(costs: dict, method: str, grid_points: int, time_step: float) -> float:
    """Give the wall seconds per simulated second of the candidate, by the cost table."""
    if method not in costs:
        raise AccuracyError(f'the step cost table has no figures for method {method!r}; '
                            'rerun python -m flexbeam_sim.benchmarks.step_cost')
    a, b = costs[method]
    return max(a + b * float(grid_points) ** COST_POWER.get(method, 1), 0.0) / time_step
