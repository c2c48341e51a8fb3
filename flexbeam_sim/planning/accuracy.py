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
4. keeps the cheapest that meets the target, by the counted cost of a
   step of each method, grid, step and drive (config/step_cost.csv,
   written by `python -m flexbeam_sim.tools.study` from operation counts,
   planning/step_cost.py; a table, not a timing taken now, so that the
   pick is the same in every run and a resimulation rebuilds the same
   model); `Choice.describe` says what it picked and what it expects,
   and what the linear beam itself leaves out at the scene's deflections
   (planning/model_form.py).

Method-agnostic: a new method in methods.METHODS is a candidate as soon as
it is registered.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import Scene
from flexbeam_sim.paths import config_dir
from flexbeam_sim.planning import model_form
from flexbeam_sim.planning import step_cost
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
COST_TABLE = step_cost.TABLE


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
    model_form_error: float = 0.0      # the linear beam's own error at `amplitude`
    amplitude: float = 0.0             # tip / L a jump to top_rate gives (at most the limit)
    linear_limit: float = 0.0          # tip / L past which the linear beam's error > target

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
        """Say what the linear beam leaves out at the scene's deflection; warn if too much."""
        if self.model_form_error <= 0.0:
            return ''
        text = (f'; the linear beam itself is off by about {self.model_form_error:.2%} of the '
                f'peak RMS at a tip deflection of {self.amplitude:.1%} of L (a jump to '
                f'{self.top_rate:.4g} rad/s, at most the validity limit), measured against a '
                f'geometrically exact beam ({model_form.TABLE}), and by more than the target '
                f'past a tip deflection of {self.linear_limit:.2%} of L')
        if target < self.model_form_error:
            text += (f'. WARNING: the target {target:.3g} cannot be met by the linear model at '
                     'these deflections; the remedy is the large-deflection effect (scene '
                     'switch large_deflection)')
        return text


def jump_amplitude(scene: Scene, rate: float) -> float:
    """
    Give the tip deflection / L a jump of the hub from rest to `rate` (nondimensional) gives.

    Each mode's share of the tip per unit jump summed (a bound of the
    peak), at most VALIDITY_LIMIT, where the node stops the linear model.
    """
    return min(abs(rate) * _reference(scene, float(rate))[2], VALIDITY_LIMIT)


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
                      _wall(costs, names[0], GRIDS[0], TIME_STEPS[0], scene.drive), scene.name,
                      horizon=horizon)
    rates = spin_range(scene, max_rate)
    span = horizon / scene.beam.time_scale
    meeting, best, cheapest = [], None, float('inf')
    for name in names:
        # at one step a finer grid only costs more, but a shorter step need not
        # (a held control period is one product however many steps it has:
        # planning/step_cost.py), so every step is searched from the coarsest
        # grid, up to the grids that cost less than the cheapest pick found so far
        for dt in TIME_STEPS:
            below = sum(_cost(costs, name, n, dt, scene.drive) < cheapest for n in GRIDS)
            if below == 0:
                continue
            found = _smallest_grid(scene, name, dt, rates, span, target, below)
            if found is None:
                break
            index, estimate = found
            if best is None or _judged(estimate) < best[0]:
                best = (_judged(estimate), name, GRIDS[index], dt)
            if _judged(estimate) > target:
                continue          # the step's own error is the floor: try a shorter one
            meeting.append((name, GRIDS[index], dt, estimate))
            cheapest = min(cheapest, _cost(costs, name, GRIDS[index], dt, scene.drive))
    if not meeting:
        if best is None:
            raise AccuracyError(f'none of the methods {names} models scene {scene.name}')
        raise AccuracyError(
            f'no candidate reaches {target:.3g} on scene {scene.name}; the most accurate is '
            f'method {best[1]}, N = {best[2]}, dt = {best[3] * 1e3:.4g} ms with {best[0]:.2%}')
    top = float(rates[-1]) / scene.beam.time_scale
    amplitude = jump_amplitude(scene, float(rates[-1]))
    # the large-deflection beam has what the linear one leaves out
    gap = 0.0 if scene.effects.large_deflection else model_form.linear_model_error(amplitude)
    limit = model_form.deflection_for(target)
    choices = [Choice(name, n, dt, err, mode, float(rates[k]) / scene.beam.time_scale,
                      _wall(costs, name, n, dt, scene.drive), scene.name, top, tip, horizon, gap,
                      amplitude, limit)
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
        reference, weight, _ = _reference(scene, float(rate))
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
def _reference(scene: Scene, rate: float) -> tuple[np.ndarray, np.ndarray, float]:
    """
    Give the converged frequencies of the first modes at `rate`, their weights, the tip per jump.

    The weight of a mode is its share of the tip's motion after a jump in
    hub rate, relative to the first mode's (at most 1); the last, the sum
    of the shares (tip / L per unit jump of the nondimensional rate).
    """
    coarse, fine = (_compiled_reference(scene, n) for n in REFERENCE_GRIDS)
    w_coarse = coarse.natural_frequencies(TIP_MODES, rate)
    w_fine, shapes = fine.modes(TIP_MODES, rate)
    ratio = REFERENCE_GRIDS[1] / REFERENCE_GRIDS[0]
    reference = w_fine + (w_fine - w_coarse) / (ratio ** 2 - 1.0)
    share = np.abs(fine.coupling @ shapes) * np.abs(fine.grid.tip @ shapes[: fine.n_bending])
    share = share / np.maximum(w_fine, 1e-300)
    return reference, np.minimum(share / share[0], 1.0), float(np.sum(share))


@lru_cache(maxsize=16)
def _compiled_reference(scene: Scene, grid_points: int):
    # a large-deflection beam's frequencies are its linearisation's: the linear model's
    linear = replace(scene, effects=replace(scene.effects, large_deflection=False))
    return methods.compile_scene(linear, grid_points, 1.0, REFERENCE_METHOD)


def step_costs(path: Path | None = None) -> dict:
    """
    Give the counted seconds of a step, {(method, N, dt ms, drive): s}, from config/step_cost.csv.

    Counts, not timings (planning/step_cost.py), so that the pick does not
    depend on the load of the machine that wrote the table.
    """
    path = Path(path) if path else config_dir() / COST_TABLE
    try:
        return step_cost.read(path)
    except (OSError, KeyError, ValueError) as err:
        raise AccuracyError(f'step cost table {path} cannot be read ({err}); run '
                            'python -m flexbeam_sim.tools.study to write it') from None


def _cost(costs: dict, method: str, grid_points: int, time_step: float, drive: str) -> float:
    """Give the candidate's wall s per simulated s by the table (inf where it has none)."""
    key = (method, grid_points, round(time_step * 1e3, 6), drive)
    return costs[key] / time_step if key in costs else float('inf')


def _wall(costs: dict, method: str, grid_points: int, time_step: float,
          drive: str = 'velocity') -> float:
    """Give the wall seconds per simulated second of the candidate, by the cost table."""
    key = (method, grid_points, round(time_step * 1e3, 6), drive)
    if key not in costs:
        raise AccuracyError(f'the step cost table has no figures for method {method!r}, '
                            f'N = {grid_points}, dt = {time_step * 1e3:g} ms, {drive} drive; '
                            'rerun python -m flexbeam_sim.tools.study')
    return costs[key] / time_step
