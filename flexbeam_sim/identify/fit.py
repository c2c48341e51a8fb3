"""
Fit a scene to recordings: the frequency step, then least squares through the simulator.

`identify(recordings, start_scene)` returns a `Result` (the fitted scene,
each parameter with its 99 % interval or the reason it is not identified,
the residuals per signal).  The steps, in order:

1. Checks on each recording, each refusal an `IdentifyError` that says
   what is wrong and what to record instead: signals missing, messages
   lost (more than MAX_MISSING of a topic), a free vibration after the
   maneuver shorter than MIN_PERIODS periods of the first mode (cut short),
   a first mode that does not stand MIN_SNR times out of the noise (too
   small a signal), a first frequency further than `max_change` from the
   start scene's (another arm).
2. Frequency domain: the matrix pencil (modal.py) gives the free
   vibration's frequencies and damping; the beam's Young's modulus is set
   so that the simulated free vibration in the same window has the
   measured first frequency (a few simulations, secant in log E), and the
   damping ratio follows the measured decay.
3. Time domain: scipy.optimize.least_squares on every recorded signal,
   each weighted by its noise (first estimated from the signal, then its
   residual), through `simulate.simulate`.  Scale parameters move in
   log(value / start); sensor biases are offsets with known Jacobian
   columns.  A sensor delay (whole model steps) is chosen between two
   passes by profiling the cost over neighbouring steps.
4. Uncertainty: the covariance (J^T J)^-1 of the whitened residuals, each
   signal's rows scaled by its residuals' correlation (a sample-and-hold or
   a slow misfit makes neighbouring residuals alike: fewer independent
   samples than messages), each scale parameter's interval checked
   against the cost itself at its edges (and widened where the cost
   rises less there).  A scale parameter whose relative standard
   deviation exceeds RELATIVE_LIMIT is not identified: it is held at its
   start value, the fit is repeated without it, and the report names the
   parameter it trades off against and the maneuver that would pin it.
5. A fit that explains less than MIN_EXPLAINED of the tip signal's
   variance is refused: the start scene cannot reproduce this arm.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
import math
from typing import Callable

from flexbeam_sim.identify.modal import estimate_modes
from flexbeam_sim.identify.modal import noise_level
from flexbeam_sim.identify.parameters import BY_NAME
from flexbeam_sim.identify.parameters import PARAMETERS
from flexbeam_sim.identify.parameters import with_damping
from flexbeam_sim.identify.signals import gaps
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.identify.signals import new_samples
from flexbeam_sim.identify.signals import Recording
from flexbeam_sim.identify.simulate import angle_drive
from flexbeam_sim.identify.simulate import Discretization
from flexbeam_sim.identify.simulate import simulate
from flexbeam_sim.model.plant import Plant
import numpy as np

MIN_PERIODS = 3.0       # of the first mode, in the free vibration after the maneuver
MIN_SNR = 10.0          # first mode amplitude over the tip signal's noise
MAX_MISSING = 0.02      # share of a topic's messages that may be missing
MIN_EXPLAINED = 0.9     # of the tip signal's variance, by the fitted scene
RELATIVE_LIMIT = 0.3    # relative standard deviation beyond which a parameter is not identified
# Two-sided 99 % of a normal distribution: a fit claims all its intervals at
# once, and seven at 95 % each would all hold only 70 % of the time (99 %: 93 %).
Z99 = 2.575829
CHI2_95 = 3.841459      # one degree of freedom
HELD_PRIOR = 0.3        # relative trust in a held parameter's start value (the scene's guess)
# Relative steps of the Jacobian's differences, small against the tightest interval:
# a signal without noise (a simulated torque) pins parameters far below a per cent,
# and a longer secant describes a cost that is not linear over it (Gauss-Newton
# stalls short of the minimum, the intervals claim a curvature the cost lacks).
FD_STEP = 1e-5          # forward differences (the fit)
UNCERTAINTY_STEP = 1e-5  # half step of the central differences (the intervals)
DEFAULT_GRID_POINTS = 8
MAX_GRID_POINTS = 20    # the first modes are converged far below it (docs/numerics.md)


class _Quit(Exception):
    pass


@dataclass
class Options:
    grid_points: int | None = None     # default: DEFAULT_GRID_POINTS
    time_step: float | None = None     # default: the recording's, else 1 ms
    method: str | None = None          # default: the recording's, else hermite
    max_change: float = 0.5            # largest relative first-frequency difference trusted
    fit_delay: bool | None = None      # default: when the start scene has sensors
    max_evaluations: int = 40          # residual evaluations per least-squares pass
    signals: tuple | None = None       # the signals to compare (default: all recorded)
    progress: Callable | None = None   # progress(text), now and then


@dataclass
class Estimate:
    name: str
    label: str
    unit: str
    kind: str
    start: float
    value: float
    std: float | None = None       # of log(value) for a scale, of the value for an offset
    identified: bool = True
    note: str = ''
    hint: str = ''

    @property
    def interval(self) -> tuple | None:
        if self.std is None or not self.identified:
            return None
        if self.kind == 'scale':
            return (self.value * math.exp(-Z99 * self.std), self.value * math.exp(Z99 * self.std))
        return (self.value - Z99 * self.std, self.value + Z99 * self.std)


@dataclass
class SignalFit:
    source: str
    name: str
    topic: str
    samples: int
    rms: float           # of the residual
    noise: float         # of the measured signal alone (second differences)
    explained: float     # share of the signal's variance the fit explains


@dataclass
class FreeVibration:
    source: str
    start: float
    end: float
    noise: float
    measured: list            # modal.Mode
    start_model: list
    fitted_model: list = field(default_factory=list)


@dataclass
class Result:
    scene: object
    start_scene: object
    estimates: list
    signals: list
    vibrations: list
    discretization: Discretization
    delay_steps: int | None = None
    delay_interval: tuple | None = None
    condition: float = 0.0
    evaluations: int = 0
    warnings: list = field(default_factory=list)
    predictions: list = field(default_factory=list)    # per recording: name -> array
    recordings: list = field(default_factory=list)     # the prepared recordings
    frequencies: dict = field(default_factory=dict)    # 'start', 'fitted' -> Hz (hub held)
    validation: list = field(default_factory=list)     # rows for recordings not fitted

    def estimate(self, name: str) -> Estimate:
        return next(e for e in self.estimates if e.name == name)


@dataclass
class _Prepared:
    recording: Recording
    compared: list
    free_start: float
    window: np.ndarray = None     # indices of the tip samples in the free vibration


def identify(recordings: list, scene, options: Options | None = None) -> Result:
    """Fit `scene`'s parameters to `recordings` (signals.Recording); see the module docstring."""
    options = options or Options()
    say = options.progress or (lambda text: None)
    if not recordings:
        raise IdentifyError('no recording given')
    if not scene.effects.flexure:
        raise IdentifyError(f'{scene.source}: the start scene is a rigid arm; identify fits a '
                            'flexible beam (start from a scene with effects.flexure true)')
    disc = _discretization(recordings, options)
    warnings = []
    prepared = [_prepare(r, options, warnings) for r in recordings]
    start_scene = scene
    scene, vibrations = _frequency_step(scene, prepared, disc, options, warnings, say)
    fit = _TimeFit(scene, prepared, disc, options, say)
    delay = None
    if options.fit_delay if options.fit_delay is not None else scene.sensors is not None:
        delay = scene.sensors.delay_steps if scene.sensors is not None else 0
    fit.delay = delay
    fit.screen()
    _warm_start(fit, scene, prepared, disc, options, say)
    fit.solve()
    if delay is not None:
        fit.profile_delay(say)
        fit.reweight()
        fit.solve()
    else:
        fit.reweight()
        fit.solve()
    fit.uncertainty()
    while True:
        worst = fit.worst_unidentified()
        if worst is None:
            break
        fit.hold(worst)
        say(f'identify: {worst} is not identified by these recordings; fitting without it')
        fit.solve()
        fit.uncertainty()
    fit.carry_the_held()
    result = fit.result(start_scene, vibrations, warnings)
    _check_explained(result)
    return result


# -- preparation and checks ------------------------------------------------------------

def _discretization(recordings, options) -> Discretization:
    first = recordings[0]
    # a `sim` recording names its grid: the fit then runs the model that made it
    grid = options.grid_points or min(first.grid_points or DEFAULT_GRID_POINTS, MAX_GRID_POINTS)
    return Discretization(grid,
                          options.time_step or first.time_step or 1e-3,
                          options.method or first.method or 'hermite')


def _prepare(recording: Recording, options: Options, warnings: list) -> _Prepared:
    source = recording.source
    if 'tip' not in recording.signals:
        raise IdentifyError(f'{source}: no tip signal (tip deflection, root strain or tip '
                            'acceleration); give its topic')
    for series in recording.signals.values():
        if series.t.size < 10:
            raise IdentifyError(f'{source}: {series.topic} holds {series.t.size} messages; '
                                'a fit needs a recording of several seconds')
        missing, where = gaps(series)
        if missing:
            share = missing / (missing + series.t.size)
            text = (f'{source}: {missing} of {missing + series.t.size} messages on '
                    f'{series.topic} are missing ({share:.1%}; {len(where)} gaps, the longest '
                    f'{max(g for _, g in where):.3g} s, the first at t = {where[0][0]:.3f} s)')
            if share > MAX_MISSING:
                raise IdentifyError(
                    text + ': the recording lost messages (a loaded machine, or a best-effort '
                    'subscription). Record again with reliable QoS, or cut the recording to a '
                    'stretch without gaps')
            warnings.append(text + '; compared only where present')
    compared = [n for n in recording.signals
                if options.signals is None or n in options.signals]
    compared = [n for n in compared if np.all(np.isfinite(recording.signals[n].y))
                and np.ptp(recording.signals[n].y) > 0.0]
    if 'tip' not in compared:
        raise IdentifyError(f'{source}: the tip signal is constant or not finite')
    if not recording.commands:
        if 'hub_angle' not in recording.signals:
            raise IdentifyError(f'{source}: no commands and no hub angle: nothing says how the '
                                'hub moved (record the commands or joint_states)')
        command = angle_drive(recording)
        recording = replace(recording, commands=[command])
        compared = [n for n in compared if n not in ('hub_angle', 'hub_rate')]
        rates = np.array([p.velocities[0] for p in command.value.points])
        moving = np.nonzero(np.abs(rates) > 0.02 * np.max(np.abs(rates)))[0]
        end = moving[-1] * 0.01 if moving.size else 0.0
        warnings.append(f'{source}: no recorded commands; the hub follows its measured angle '
                        '(hub angle and rate are the input, not compared)')
    else:
        end = recording.maneuver_end()
    tip = recording.signals['tip']
    period = float(np.median(np.diff(tip.t)))
    return _Prepared(recording, compared, end + 2.0 * period)


def _window(p: _Prepared) -> np.ndarray:
    """Give the indices of the tip samples in the free vibration: new samples, no gap."""
    tip = p.recording.signals['tip']
    index = np.arange(tip.t.size)
    index = index[tip.t >= p.free_start]
    t, y = tip.t[index], tip.y[index]
    changed = np.concatenate([[True], np.diff(y) != 0.0]) if y.size else np.array([], bool)
    if y.size and changed.mean() <= 0.7:
        index, t = index[changed], t[changed]
    if index.size < 3:
        return index
    period = float(np.median(np.diff(t)))
    breaks = np.nonzero(np.diff(t) > 1.5 * period)[0]
    edges = np.concatenate([[-1], breaks, [t.size - 1]])
    best = int(np.argmax(np.diff(edges)))
    return index[edges[best] + 1:edges[best + 1] + 1]


def _first(modes: list, duration: float):
    """Give the lowest mode with two cycles in the window and 1 % of the largest amplitude."""
    modes = [m for m in modes if m.frequency * duration >= 2.0]
    if not modes:
        return None
    biggest = max(m.amplitude for m in modes)
    return next(m for m in modes if m.amplitude >= 0.01 * biggest)


def _held_frequency(scene, disc) -> float:
    plant = Plant(replace(scene, sensors=None), disc.grid_points, disc.time_step, disc.method)
    return float(plant.model.modes(1)[0][0]) / scene.beam.time_scale / (2.0 * math.pi)


def _frequency_step(scene, prepared, disc, options, warnings, say):
    vibrations, measured = [], []
    reference = _held_frequency(scene, disc)
    for p in prepared:
        source = p.recording.source
        tip = p.recording.signals['tip']
        p.window = _window(p)
        t, y = tip.t[p.window], tip.y[p.window]
        duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
        noise = noise_level(y)
        modes = estimate_modes(y, float(np.median(np.diff(t))), noise) if t.size > 12 else []
        first = _first(modes, duration)
        frequency = first.frequency if first is not None else reference
        if duration * frequency < MIN_PERIODS:
            raise IdentifyError(
                f'{source}: the recording ends {duration:.3g} s after the maneuver (t = '
                f'{p.free_start:.3f} s): {duration * frequency:.2g} periods of the first mode '
                f'({frequency:.4g} Hz); the frequency step needs at least {MIN_PERIODS:g}. '
                f'Record at least {MIN_PERIODS / frequency:.3g} s of free vibration after '
                'the maneuver (the recording was cut short?)')
        peak = float(np.max(np.abs(y - np.mean(y))))
        if first is None or first.amplitude < MIN_SNR * noise:
            amplitude = first.amplitude if first is not None else peak
            raise IdentifyError(
                f'{source}: the tip signal is too small: its free vibration after the '
                f'maneuver ({amplitude:.3g} {tip.unit(p.recording.tip_meaning)}) stands only '
                f'{amplitude / max(noise, 1e-300):.3g} times out of its noise ({noise:.3g}); '
                f'the fit needs {MIN_SNR:g} times. Record a faster or larger maneuver, or '
                'check the tip sensor and its topic')
        measured.append((first, p))
        vibrations.append(FreeVibration(source, float(t[0]), float(t[-1]), noise, modes, []))
    # the recording whose first mode stands out most sets the frequency
    best = max(range(len(measured)), key=lambda i: measured[i][0].amplitude
               / max(vibrations[i].noise, 1e-300))
    target, p = measured[best]

    def model_first(s):
        pred = simulate(s, p.recording, disc, names=['tip'])
        y = pred.values['tip'][p.window]
        t = p.recording.signals['tip'].t[p.window]
        modes = estimate_modes(y, float(np.median(np.diff(t))), 0.0)
        return _first(modes, float(t[-1] - t[0])), modes

    say('identify: frequency step (matrix pencil on the free vibration)')
    model, modes = model_first(scene)
    vibrations[best].start_model = modes
    if model is None:
        raise IdentifyError(f'{scene.source}: the start scene shows no free vibration in the '
                            f'window {vibrations[best].start:.3f} to {vibrations[best].end:.3f} s '
                            f'of {p.recording.source}')
    ratio = target.frequency / model.frequency
    if not 1.0 / (1.0 + options.max_change) <= ratio <= 1.0 + options.max_change:
        raise IdentifyError(
            f'{p.recording.source}: the recorded first mode is at {target.frequency:.4g} Hz, '
            f'the start scene {scene.source} gives {model.frequency:.4g} Hz in the same '
            f'window ({ratio:.3g} times): more than the {options.max_change:.0%} a start '
            'scene is trusted to be off by. A recording of another arm? Start from a scene of '
            'this arm (or raise --max-change if the scene is only a rough guess)')
    # E so that the simulated first frequency is the measured one: f ~ sqrt(E) near it
    base = scene.beam.youngs_modulus
    x, slope = 0.0, 0.5
    error = math.log(model.frequency / target.frequency)
    for _ in range(5):
        if abs(error) < 2e-5:
            break
        step = -error / slope
        stiffer = replace(scene.beam, youngs_modulus=base * math.exp(x + step))
        candidate = replace(scene, beam=stiffer)
        found, _ = model_first(candidate)
        if found is None:
            break
        new_error = math.log(found.frequency / target.frequency)
        if new_error != error:
            slope = min(max((new_error - error) / step, 0.1), 1.0)
        x, error, scene = x + step, new_error, candidate
        say(f'identify: E x {math.exp(x):.4f} gives the first mode within {abs(error):.1e}')
    model, modes = model_first(scene)
    if model is not None and model.damping > 0.0:
        if scene.effects.damping_ratio > 0.0:
            factor = min(max(target.damping / model.damping, 0.2), 5.0)
            scene = with_damping(scene, scene.effects.damping_ratio * factor)
    undamped = scene.effects.damping_ratio == 0.0
    if model is not None and undamped and target.damping - model.damping > 3e-3:
        scene = with_damping(scene, target.damping - model.damping)
        warnings.append(f'the start scene has no damping; the free vibration decays at a ratio '
                        f'{target.damping:.3g}, so effects.damping_ratio is fitted')
    return scene, vibrations


# -- the time-domain fit ---------------------------------------------------------------

def _warm_start(fit, scene, prepared, disc, options, say) -> None:
    """
    Fit the maneuver and the first period after it before the whole recording.

    An oscillation simulated a little off in frequency or phase drifts
    further out of step with every period: far from the optimum the cost
    of a long recording has many valleys, and Gauss-Newton steps get short.
    The first period after the maneuver holds the same parameters with
    little drift, and costs a fraction of the simulation.
    """
    period = 1.0 / _held_frequency(scene, disc)
    horizon = max(p.free_start for p in prepared) + period
    if horizon >= min(p.recording.end for p in prepared) - period:
        return
    short = [_Prepared(replace(p.recording, signals={
        name: replace(series, t=series.t[series.t <= horizon], y=series.y[series.t <= horizon])
        for name, series in p.recording.signals.items()}), p.compared, p.free_start)
        for p in prepared]
    warm = _TimeFit(scene, short, disc, options, say)
    warm.delay, warm.held = fit.delay, dict(fit.held)
    say(f'identify: the first {horizon:.2f} s first')
    warm.solve()
    fit.x = warm.x.copy()
    fit.evaluations += warm.evaluations


class _TimeFit:

    def __init__(self, scene, prepared, disc, options, say):
        self.base = scene
        self.prepared = prepared
        self.disc = disc
        self.options = options
        self.say = say
        self.delay = None
        self.evaluations = 0
        compared = {n for p in prepared for n in p.compared}
        self.params = [q for q in PARAMETERS if q.present(scene) and (
            q.get(scene) > 0.0 if q.kind == 'scale' else q.signal in compared)]
        self.held = {}                       # name -> note
        self.tied = {}                       # name -> note: fitted, but tied to a held one
        self.x = np.array([0.0 if q.kind == 'scale' else q.get(scene) for q in self.params])
        self.std = np.full(self.x.size, np.nan)
        self.correlation = None
        self.condition = 0.0
        self.converged = True
        self._cache = {}
        self.sigma = {}
        counts = scene.sensors.counts_per_revolution if scene.sensors is not None else 0
        for i, p in enumerate(prepared):
            for name in p.compared:
                y = p.recording.signals[name].y
                spread = float(np.std(y)) or 1.0
                # an encoder's counts are noise of a twelfth of a count squared, which
                # second differences of a staircase (mostly 0) do not see
                quantum = 2.0 * math.pi / counts / math.sqrt(12.0) \
                    if name == 'hub_angle' and counts else 0.0
                self.sigma[i, name] = max(noise_level(y), quantum, 1e-3 * spread)
        self.factor = dict.fromkeys(self.sigma, 1.0)

    # the parameter vector -------------------------------------------------------------
    @property
    def free(self) -> list:
        return [j for j, q in enumerate(self.params) if q.name not in self.held]

    def scene_at(self, x) -> object:
        scene = self.base
        for q, value in zip(self.params, x):
            if q.kind == 'scale':
                scene = q.put(scene, q.get(self.base) * math.exp(value))
        return scene

    def _predict(self, x, delay):
        key = (tuple(np.round(x, 15)), delay)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            scene = self.scene_at(x)
            self._cache[key] = [simulate(scene, p.recording, self.disc, delay, p.compared)
                                for p in self.prepared]
            self.evaluations += 1
        return self._cache[key]

    def residuals(self, x, delay=None, weighted=True):
        delay = self.delay if delay is None else delay
        predictions = self._predict(self._sim_part(x), delay)
        offsets = {q.signal: v for q, v in zip(self.params, x) if q.kind == 'offset'}
        parts = []
        for i, (p, pred) in enumerate(zip(self.prepared, predictions)):
            for name in p.compared:
                r = p.recording.signals[name].y - pred.values[name] - offsets.get(name, 0.0)
                if weighted:
                    r = r / (self.sigma[i, name] * self.factor[i, name])
                parts.append(r)
        return np.concatenate(parts)

    def _sim_part(self, x):
        return np.array([v if q.kind == 'scale' else 0.0 for q, v in zip(self.params, x)])

    def jacobian(self, x, step=FD_STEP, central=False):
        base = self.residuals(x)
        columns = []
        for j in self.free:
            q = self.params[j]
            if q.kind == 'scale':
                moved = x.copy()
                moved[j] += step
                if central:
                    back = x.copy()
                    back[j] -= step
                    columns.append((self.residuals(moved) - self.residuals(back)) / (2 * step))
                else:
                    columns.append((self.residuals(moved) - base) / step)
            else:
                column = []
                for i, p in enumerate(self.prepared):
                    for name in p.compared:
                        n = p.recording.signals[name].y.size
                        weight = -1.0 / (self.sigma[i, name] * self.factor[i, name])
                        column.append(np.full(n, weight if name == q.signal else 0.0))
                columns.append(np.concatenate(column))
        return np.column_stack(columns)

    # passes -----------------------------------------------------------------------------
    def solve(self):
        from scipy.optimize import least_squares
        free = self.free
        if not free:
            return
        x = self.x.copy()

        def full(z):
            x[free] = z
            return x

        def fun(z):
            r = self.residuals(full(z))
            self.say(f'identify: {self.evaluations} simulations, cost {0.5 * r @ r:.6g}')
            return r

        z0 = self.x[free]
        scales = [0.1 if self.params[j].kind == 'scale' else self._offset_scale(j) for j in free]
        bounds = ([-2.5 if self.params[j].kind == 'scale' else -np.inf for j in free],
                  [2.5 if self.params[j].kind == 'scale' else np.inf for j in free])
        # stop once a step changes the cost by a part in 1e8: the parameters then move
        # far less than their deviations, and more iterations only cost simulations
        solution = least_squares(fun, z0, jac=lambda z: self.jacobian(full(z)), bounds=bounds,
                                 x_scale=np.array(scales), xtol=1e-8, ftol=1e-8, gtol=1e-10,
                                 max_nfev=self.options.max_evaluations)
        self.x[free] = solution.x
        self.converged = solution.status > 0     # 0: stopped at max_evaluations

    def _offset_scale(self, j):
        signal = self.params[j].signal
        return max(v for (i, name), v in self.sigma.items() if name == signal)

    def reweight(self):
        """Weight each signal by its own residual (noise and misfit), floored by its spread."""
        r = self.split(self.residuals(self.x, weighted=False))
        for key, res in r.items():
            y = self.prepared[key[0]].recording.signals[key[1]].y
            spread = float(np.std(y)) or 1.0
            self.sigma[key] = max(float(np.sqrt(np.mean(res ** 2))), 1e-5 * spread)

    def split(self, r) -> dict:
        out, at = {}, 0
        for i, p in enumerate(self.prepared):
            for name in p.compared:
                n = p.recording.signals[name].y.size
                out[i, name] = r[at:at + n]
                at += n
        return out

    def profile_delay(self, say):
        """Choose the sensor delay (whole model steps) with the least cost, the rest held."""
        costs = {}
        for d in range(max(0, self.delay - 3), self.delay + 4):
            r = self.residuals(self.x, delay=d)
            costs[d] = float(r @ r)
        best = min(costs, key=costs.get)
        say(f'identify: sensor delay {best} steps (costs {costs})')
        self.delay = best
        self._delay_costs = costs

    def uncertainty(self):
        raw = self.split(self.residuals(self.x, weighted=False))
        for key, res in raw.items():
            if res.size > 2 and np.std(res) > 0.0:
                rho = float(np.corrcoef(res[:-1], res[1:])[0, 1])
                rho = min(max(rho, 0.0), 0.95)
                self.factor[key] = math.sqrt((1.0 + rho) / (1.0 - rho))
        jac = self.jacobian(self.x, UNCERTAINTY_STEP, central=True)
        r = self.residuals(self.x)
        dof = max(r.size - jac.shape[1], 1)
        scale = max(float(r @ r) / dof, 1.0)     # noise the weights underrate widens the interval
        norms = np.linalg.norm(jac, axis=0)
        norms[norms == 0.0] = 1.0
        values = np.linalg.svd(jac / norms, compute_uv=False)
        self.condition = float(values[0] / values[-1]) if values[-1] > 0 else math.inf
        covariance = _covariance(jac) * scale
        std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        fitted = 0.5 * float(r @ r)

        def rise(step):
            x = self.x.copy()
            x[self.free] += step
            moved = self.residuals(x)
            return 0.5 * float(moved @ moved) - fitted
        std = widened_by_the_cost(rise, covariance, std, scale,
                                  [self.params[j].kind == 'scale' for j in self.free])
        self.std[:] = np.nan
        self.std[self.free] = std
        outer = np.outer(std, std)
        usable = np.isfinite(outer) & (outer > 0.0)
        self.correlation = np.where(usable, covariance / np.where(usable, outer, 1.0), 0.0)
        if self.delay is not None and hasattr(self, '_delay_costs'):
            best = self._delay_costs[self.delay]
            inside = [d for d, c in self._delay_costs.items() if c - best <= CHI2_95 * scale]
            self.delay_interval = (min(inside), max(inside))

    def screen(self):
        """
        Hold, before any fit, the parameters the recordings cannot see at the start.

        The covariance here is the weights' alone (not scaled by the misfit,
        which is large before the fit): what the data could tell at best.
        A parameter whose relative deviation even so exceeds RELATIVE_LIMIT
        would only wander in the fit (a lag much shorter than a sample).
        """
        held = []
        while True:
            jac = self.jacobian(self.x)
            std = np.sqrt(np.clip(np.diag(_covariance(jac)), 0.0, None))
            worst, largest = None, RELATIVE_LIMIT
            for k, j in enumerate(self.free):
                if self.params[j].kind == 'scale' and not std[k] <= largest:
                    worst, largest = j, std[k]
            if worst is None:
                return held
            name = self.params[worst].name
            self.held[name] = (f'no visible effect on these signals (relative deviation '
                               f'{largest:.0%} at best)')
            held.append(name)
            self.say(f'identify: {name} is not seen by these recordings; held')

    def worst_unidentified(self):
        worst, largest = None, RELATIVE_LIMIT
        for k, j in enumerate(self.free):
            q = self.params[j]
            if q.kind == 'scale' and not self.std[j] <= largest:
                worst, largest = q.name, self.std[j] if math.isfinite(self.std[j]) else math.inf
                partner = int(np.argmax(np.where(np.arange(len(self.free)) == k, 0.0,
                                                 np.abs(self.correlation[k]))))
                self._partner = (self.params[self.free[partner]].name,
                                 float(self.correlation[k, partner])) if len(self.free) > 1 \
                    else None
        if worst is not None:
            std = self.std[self.params.index(BY_NAME[worst])]
            note = (f'relative uncertainty {std:.0%}' if math.isfinite(std)
                    else 'no effect on the signals')
            if self._partner is not None:
                note += f', trades off against {self._partner[0]} (r = {self._partner[1]:+.2f})'
            self.held[worst] = note
        return worst

    def carry_the_held(self):
        """
        Widen the intervals by what the held parameters' start values leave open.

        A held parameter keeps its start value, which is a guess: trusted
        to HELD_PRIOR (relative), no better.  Where the recordings tie
        another parameter to it (a velocity loop tuned on the rigid
        inertia commands torques in proportion to the inertia, so without
        the torque recorded only ratios of stiffness, inertias and friction
        show), that parameter's value is as uncertain as the held one makes
        it: its interval takes the shift the fit would make per unit of the
        held value (the least-squares regression on the held column), times
        HELD_PRIOR, in quadrature, and its note names the held parameter.
        """
        held = [j for j, q in enumerate(self.params)
                if q.name in self.held and q.kind == 'scale']
        free = self.free
        if not held or not free:
            return
        jac = self.jacobian(self.x, UNCERTAINTY_STEP, central=True)
        pinv = np.linalg.pinv(jac)
        added = np.zeros(len(free))
        biggest = {}
        for j in held:
            column = self._column(j)
            shift = -(pinv @ column) * HELD_PRIOR
            added += shift ** 2
            for k, value in enumerate(shift):
                if abs(value) > abs(biggest.get(k, (0.0, ''))[0]):
                    biggest[k] = (float(value), self.params[j].name)
        for k, j in enumerate(free):
            if not math.isfinite(self.std[j]) or self.params[j].kind != 'scale':
                continue
            widened = math.sqrt(self.std[j] ** 2 + added[k])
            if widened > 1.5 * self.std[j]:
                value, name = biggest[k]
                self.tied[self.params[j].name] = (
                    f'tied to {name} (held at its start value): {value:+.0%} per '
                    f'{HELD_PRIOR:.0%} of it; the interval carries that. To separate '
                    f'them: {BY_NAME[name].hint}')
            self.std[j] = widened

    def _column(self, j):
        """Give the whitened residuals' central difference in parameter j (held or not)."""
        moved, back = self.x.copy(), self.x.copy()
        moved[j] += UNCERTAINTY_STEP
        back[j] -= UNCERTAINTY_STEP
        return (self.residuals(moved) - self.residuals(back)) / (2 * UNCERTAINTY_STEP)

    def hold(self, name):
        j = self.params.index(BY_NAME[name])
        self.x[j] = 0.0

    # the result -------------------------------------------------------------------------
    def result(self, start_scene, vibrations, warnings) -> Result:
        if not self.converged:
            warnings.append(
                f'the least-squares fit stopped at {self.options.max_evaluations} evaluations '
                'before it converged: the values and intervals are those of an unfinished fit '
                '(raise --max-evaluations, or record a maneuver that keeps the hub moving)')
        scene = self.scene_at(self.x)
        estimates = []
        for j, q in enumerate(self.params):
            start = q.get(self.base) if q.kind == 'scale' else q.get(self.base)
            value = start * math.exp(self.x[j]) if q.kind == 'scale' else float(self.x[j])
            held = q.name in self.held
            estimates.append(Estimate(
                q.name, q.label, q.unit or _signal_unit(self.prepared, q.signal), q.kind,
                q.get(start_scene) if q.kind == 'scale' else q.get(start_scene),
                value, None if held else float(self.std[j]), not held,
                self.held.get(q.name, self.tied.get(q.name, '')), q.hint))
        raw = self.split(self.residuals(self.x, weighted=False))
        signals = []
        for (i, name), res in raw.items():
            series = self.prepared[i].recording.signals[name]
            spread = float(np.var(series.y))
            signals.append(SignalFit(self.prepared[i].recording.source, name, series.topic,
                                     res.size, float(np.sqrt(np.mean(res ** 2))),
                                     noise_level(new_samples(series.t, series.y)[1]),
                                     1.0 - float(np.var(res)) / spread if spread else 1.0))
        scene = _with_sensors(scene, self.base, estimates, self.delay, signals)
        predictions = [p.values for p in self._predict(self._sim_part(self.x), self.delay)]
        offsets = {e.name: e.value for e in estimates if e.kind == 'offset'}
        for values in predictions:
            for q in PARAMETERS:
                if q.kind == 'offset' and q.name in offsets and q.signal in values:
                    values[q.signal] = values[q.signal] + offsets[q.name]
        for v, p in zip(vibrations, self.prepared):
            if p.window is not None and p.window.size > 12:
                index = self.prepared.index(p)
                t = p.recording.signals['tip'].t[p.window]
                y = predictions[index]['tip'][p.window]
                v.fitted_model = estimate_modes(y, float(np.median(np.diff(t))), 0.0)
        return Result(scene, start_scene, estimates, signals, vibrations, self.disc,
                      self.delay, getattr(self, 'delay_interval', None), self.condition,
                      self.evaluations, warnings, predictions,
                      [p.recording for p in self.prepared],
                      {'start': _held_frequency(start_scene, self.disc),
                       'fitted': _held_frequency(scene, self.disc)})


def widened_by_the_cost(rise: Callable, covariance, std, scale: float, checked) -> np.ndarray:
    """
    Give the deviations `std`, widened where the cost does not bear them out.

    The Jacobian's claim is local: a cost made rough by stick-slip friction
    (a sticking hub lets go a step earlier), or not quadratic over the
    interval, or a fit short of its minimum, each make it claim more than
    the data holds.  So each `checked` parameter k is moved to either edge
    of its interval, the others along their correlation with it (the
    linearised profile: covariance[:, k] / covariance[k, k] per unit of k),
    where the cost must rise (`rise(step)`: the cost there less the fit's)
    by Z99^2 / 2 times `scale`.  A parabola through the two rises and the
    fit gives the interval the cost does bear: wider where it rises less or
    is lower to one side, never narrower; a cost that does not rise leaves
    the parameter unidentified (an infinite deviation).
    """
    std = np.array(std, dtype=float)
    expected = 0.5 * Z99 ** 2 * scale
    for k, check in enumerate(checked):
        if not check or not 0.0 < std[k] < math.inf:
            continue
        edge = covariance[:, k] / covariance[k, k] * (Z99 * std[k])
        if not np.all(np.isfinite(edge)):
            continue
        up, down = rise(edge), rise(-edge)
        curvature = 0.5 * (up + down)       # of the parabola in t, t = +-1 at the edges
        if curvature <= 0.0:
            std[k] = math.inf
            continue
        lowest = -0.25 * (up - down) / curvature
        std[k] *= max(abs(lowest) + math.sqrt(expected / curvature), 1.0)
    return std


def _covariance(jac: np.ndarray) -> np.ndarray:
    """
    Give (J^T J)^-1, with an infinite variance along the directions J does not see.

    Columns are normalised first, so the cut-off (1e-10 of the largest
    singular value) is about the parameters' correlation, not their units.
    """
    norms = np.linalg.norm(jac, axis=0)
    blind = norms == 0.0
    norms[blind] = 1.0
    _, values, vh = np.linalg.svd(jac / norms, full_matrices=False)
    seen = values > 1e-10 * values[0] if values.size else values
    inverse = np.where(seen, 1.0 / np.where(seen, values, 1.0) ** 2, 0.0)
    covariance = (vh.T * inverse) @ vh / np.outer(norms, norms)
    unseen = vh[~seen]
    weak = np.any(np.abs(unseen) > 1e-3, axis=0) | blind if unseen.size else blind
    covariance[weak, :] = 0.0
    covariance[:, weak] = 0.0
    covariance[weak, weak] = np.inf
    return covariance


def _signal_unit(prepared, signal) -> str:
    for p in prepared:
        if signal in p.recording.signals:
            return p.recording.signals[signal].unit(p.recording.tip_meaning)
    return ''


def _with_sensors(scene, base, estimates, delay, signals):
    """Put the fitted biases, delay and the residual noise into the scene's sensors."""
    if base.sensors is None:
        return scene
    spec = base.sensors
    values = {e.name: e.value for e in estimates}
    noise = {s.name: s.rms for s in signals}
    rate = replace(spec.hub_rate, bias=values.get('rate_bias', spec.hub_rate.bias),
                   noise=noise.get('hub_rate', spec.hub_rate.noise))
    tip = spec.tip_deflection
    if 'tip_bias' in values:
        tip = replace(tip, bias=values['tip_bias'], noise=noise.get('tip', tip.noise))
    spec = replace(spec, hub_rate=rate, tip_deflection=tip,
                   delay_steps=spec.delay_steps if delay is None else delay)
    return replace(scene, sensors=spec)


def _check_explained(result: Result) -> None:
    for s in result.signals:
        if s.name == 'tip' and s.explained < MIN_EXPLAINED:
            raise IdentifyError(
                f'{s.source}: the fitted scene explains only {s.explained:.0%} of the tip '
                f'signal ({s.topic}; residual {s.rms:.3g}, noise {s.noise:.3g}): the start '
                f'scene cannot reproduce this arm (a recording of another arm, or an effect '
                'the scene lacks: a payload, friction, a motor?)')
        if s.explained < MIN_EXPLAINED:
            result.warnings.append(f'{s.source}: the fit explains only {s.explained:.0%} of '
                                   f'{s.topic} ({s.name})')
