"""
Maneuver planning: hub velocity commands that leave chosen modes at rest.

The thesis's maneuver is a rectangular pulse of hub rate: the hub turns by
`angle` at a constant rate in time te.  While the hub spins at rate r, mode n
of the beam oscillates in the turning frame at kappa_n(r) (for simple flexure
kappa_n^2 = w_n^2 - r^2); the pulse leaves mode n at rest when
kappa_n(angle/te) te = 2 k pi (thesis eq. 4.15, generalised to mode n and to
any model whose frequency depends on the spin).

Beside it: a pulse with half-cosine edges, and input-shaped pulses (ZV, ZVD,
Singer & Seering 1990; EI, Singhose et al. 1994; see shapers.py) in which each
edge is split into a few smaller steps half a vibration period apart; and
sequences of any of these.

A `Plan` carries the command in SI units and what the exact modal solution
predicts for it: the hub torque, the peak tip deflection, and the vibration
left in each of the first modes.  Plans the model cannot honour raise
`PlanError` with the reason.  No ROS here: the trajectory node sends plans.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from functools import lru_cache
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import BeamParameters
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.planning import model_form
from flexbeam_sim.planning.shapers import SHAPERS
import numpy as np
from scipy.optimize import brentq

SHAPES = ('rectangular', 'smoothed', 'zv', 'zvd', 'ei')
RESIDUAL_MODES = 4       # modes whose residual vibration a plan reports
PREDICTION_MODES = 8     # modes of the series that predicts deflection and torque (the thesis's 8)
# What one plan may cost, checked before anything is allocated: the points
# of the command sent, the samples of its prediction by the exact modal
# series (about 400 bytes each), and the steps of a finite-difference
# prediction (the scene's reference model, or the simulator's grid).
MAX_PROFILE_POINTS = 100_000
# the smallest turn a plan makes (rad): far below any encoder, far above where a rate
# squared underflows
MIN_ANGLE = 1e-9
MAX_PREDICTION_SAMPLES = 600_000
MAX_SIMULATED_STEPS = 500_000


class PlanError(ValueError):
    """A maneuver the model cannot honour; the message says why."""


# -- the model the plan is made for ----------------------------------------------------
@dataclass(frozen=True)
class PlanningModel:
    """
    The beam a plan is for, and whose frequencies it cancels.

    grid_points = 0 plans for the exact continuum (the thesis's te).
    grid_points = N plans for the simulator's finite-difference grid of that
    size and method: its first frequency differs from the exact one by
    0.13 % at N = 20, enough to leave 2.7 % of a pulse's worst-case residual
    in the simulator when the exact te is used.  time_step (s), with a grid,
    also accounts for the time scheme's own frequency shift.
    """

    beam: BeamParameters
    grid_points: int = 0
    method: str = methods.DEFAULT_METHOD
    time_step: float = 0.0
    # the scene's effects (fd.Effects, damping left out): with any on, the
    # frequencies come from the scene's FD model, on REFERENCE_GRID cells
    # when grid_points is 0, since the modal solution is for simple flexure
    effects: Effects = SIMPLE_FLEXURE

    def __post_init__(self):
        if self.grid_points and self.method not in methods.METHODS:
            raise PlanError(f'unknown method {self.method!r}; '
                            f'choose from {tuple(methods.METHODS)}')
        if self.grid_points < 0 or (self.grid_points and self.grid_points < 5):
            raise PlanError('grid_points must be 0 (exact beam) or at least 5, '
                            f'got {self.grid_points}')
        if not (math.isfinite(self.time_step) and self.time_step >= 0.0):
            raise PlanError('time_step must be 0 or a positive number of seconds, '
                            f'got {self.time_step}')

    @property
    def time_scale(self) -> float:
        return self.beam.time_scale

    def natural_frequency(self, mode: int) -> float:
        """Rad/s of `mode` with the hub at rest."""
        return frequency_at_spin(self, mode, 0.0) / self.time_scale

    def describe(self) -> str:
        if not self.grid_points:
            return 'the exact cantilever modes'
        text = f"the simulator's grid (N = {self.grid_points}, method {self.method}"
        if self.time_step:
            text += f', time step {self.time_step * 1e3:g} ms'
        return text + ')'


def frequency_at_spin(model: PlanningModel, mode: int, rate: float) -> float:
    """
    Return the nondimensional frequency of `mode` in the turning frame at spin `rate`.

    It is the frequency at which `mode` oscillates while the hub spins at the
    nondimensional `rate`; 0 if it does not oscillate.

    The one place that knows where the frequencies come from: the exact
    cantilever modes for the exact beam of simple flexure (kappa^2 = w^2 -
    rate^2), else the compiled model's own (base.ArmModel): its discrete
    frequency as its time scheme rings it when planned for a grid and step,
    its spatial one on REFERENCE_GRID cells for the exact beam of a scene
    with effects (the modal solution is for simple flexure only).
    """
    if mode < 1:
        raise PlanError(f'mode must be 1 or more, got {mode}')
    if not model.grid_points and model.effects == SIMPLE_FLEXURE:
        rest = _exact_frequencies(model.beam, max(mode, RESIDUAL_MODES))
        kappa2 = float(rest[mode - 1]) ** 2 - rate * rate
        return math.sqrt(kappa2) if kappa2 > 0.0 else 0.0
    time_step = model.time_step / model.time_scale if model.grid_points else 0.0
    return _model_frequency(model.beam, model.effects, model.grid_points or REFERENCE_GRID,
                            model.method, time_step, mode, round(rate, 15))


REFERENCE_GRID = 100


@lru_cache(maxsize=4096)
def _model_frequency(beam, effects, grid_points, method, time_step, mode, rate) -> float:
    model = _compiled(beam, effects, grid_points, method, time_step or 1.0)
    try:
        if time_step:
            return model.step_frequency(mode, rate)
        frequencies = model.natural_frequencies(mode, rate)
    except ValueError as err:
        raise PlanError(str(err)) from None
    if mode > len(frequencies):
        raise PlanError(f'mode {mode} does not exist on a grid of {grid_points} points')
    return float(frequencies[mode - 1])


@lru_cache(maxsize=8)
def _compiled(beam, effects, grid_points, method, time_step):
    # the frequencies at rest do not depend on the step; any step compiles the grid
    return methods.compile_model(beam.nondimensional(), grid_points, time_step, method, effects)


@lru_cache(maxsize=32)
def _exact_frequencies(beam: BeamParameters, count: int) -> np.ndarray:
    return ModalBeam.build(beam.nondimensional(), count).frequency


def cancelling_pulse_time(model: PlanningModel, angle: float, mode: int, k: int) -> float:
    """
    Te (s) of the rectangular pulse through `angle` that leaves `mode` at rest.

    kappa_mode(angle/te) te = 2 k pi, solved for any kappa(rate).
    """
    _check_angle(angle)
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise PlanError(f'k (the number of vibration periods of the mode during the pulse) '
                        f'must be a positive integer, got {k!r}')
    ts = model.time_scale
    w1 = frequency_at_spin(model, 1, 0.0)
    target = 2.0 * math.pi * k

    def excess(te):
        return te * frequency_at_spin(model, mode, angle / te) - target

    # the rate must stay below the first natural frequency: te > angle / w1
    shortest = angle / w1 * (1.0 + 1e-9)
    if excess(shortest) >= 0.0:
        raise PlanError(
            f'no pulse through {angle:g} rad cancels mode {mode} with k = {k} at a rate below the '
            f'first natural frequency ({w1 / ts:.4g} rad/s): '
            f'it would take te < {shortest * ts:.4g} s; '
            f'choose a larger k')
    longest = max(2.0 * shortest, 2.0 * target / frequency_at_spin(model, mode, 0.0))
    while excess(longest) < 0.0:
        longest *= 2.0
    te = brentq(excess, shortest, longest, xtol=1e-13 * longest, rtol=4 * np.finfo(float).eps)
    return te * ts


# -- plans ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plan:
    """
    A hub maneuver in SI units and what the exact modal solution predicts for it.

    profile: the command exactly as it is sent, piecewise-constant rates
    (rad/s) from the start of the maneuver (s): a VelocitySteps.
    """

    shape: str
    angle: float                  # rad, net turn of the hub
    final_time: float             # s, te of the rectangular pulse the command is built on
    rate: float                   # rad/s, the plateau rate
    duration: float               # s, from the start until the hub is at rest for good
    profile: object = field(repr=False)
    model: PlanningModel = field(repr=False)
    cancels: str = ''             # what the plan is designed to leave at rest
    composition: str = ''         # how copies of one maneuver make up a sequence
    peak_torque: float = 0.0      # N m, largest hub torque between the rate jumps
    edge_impulses: tuple = ()     # (time s, angular impulse N m s) at each rate jump
    # m, tip amplitude of each first mode's vibration after the maneuver
    residual: tuple = ()
    peak_tip_deflection: float = 0.0   # m
    mode_frequencies: tuple = ()  # Hz, the first modes at rest, of the exact beam
    # m, as `residual` but in the simulator's grid and time scheme
    # (only when planned for a grid with its time step)
    grid_residual: tuple = ()
    prediction: str = ''          # what predicted torque, tip and residual (series or grid)

    def residual_ratio(self, other: 'Plan', mode: int = 1) -> float:
        return self.residual[mode - 1] / other.residual[mode - 1]

    def describe(self, accuracy_target: float = 0.0) -> str:
        """Say what the plan is and predicts; against `accuracy_target` (0: none) if given."""
        beam = self.model.beam
        lines = [f'maneuver: {_SHAPE_NAMES[self.shape]} '
                 f'through {math.degrees(self.angle):.4g} deg '
                 f'({self.angle:.6g} rad), planned on {self.model.describe()}']
        if self.cancels:
            lines.append(f'  designed to leave {self.cancels} at rest')
        if self.composition:
            lines.append(f'  sequence: {self.composition}')
        lines.append(f'  te = {self.final_time:.6f} s, rate = {self.rate:.6f} rad/s; '
                     f'the hub is at rest from {self.duration:.6f} s')
        if self.shape == 'smoothed':
            lines.append(f'  sent as {len(self.profile.times)} rate steps; '
                         'the hub torque is smooth')
        elif self.edge_impulses:
            biggest = max(abs(j) for _, j in self.edge_impulses)
            lines.append(f'  hub torque: {len(self.edge_impulses)} impulse(s) at the rate jumps, '
                         f'largest {biggest:.4g} N m s (hub inertia x jump; '
                         'a simulator spreads each over one time '
                         f'step, e.g. {biggest / 1e-3:.3g} N m at 1 ms)')
        impulsive = self.edge_impulses and self.shape != 'smoothed'
        lines.append(f'  peak hub torque {"between the jumps " if impulsive else ""}'
                     f'{self.peak_torque:.4g} N m ({self.prediction})')
        lines.append(f'  peak tip deflection {self.peak_tip_deflection * 1e3:.4g} mm '
                     f'({self.peak_tip_deflection / beam.length:.2%} of L; '
                     f'the limit is {VALIDITY_LIMIT:.0%})')
        lines.append('  ' + linear_model_verdict(self.peak_tip_deflection / beam.length,
                                                 accuracy_target))
        lines.append(f'  vibration left after the maneuver (tip amplitude, {self.prediction}):')
        for n, (amplitude, hz) in enumerate(zip(self.residual, self.mode_frequencies), start=1):
            lines.append(f'    mode {n} ({hz:.4f} Hz): {amplitude:.3e} m'
                         + (f'; in the simulator {self.grid_residual[n - 1]:.3e} m'
                            if self.grid_residual else ''))
        return '\n'.join(lines)


def linear_model_verdict(amplitude: float, target: float = 0.0) -> str:
    """Say the linear beam's own error at a peak tip deflection `amplitude` / L, and its remedy."""
    try:
        gap = model_form.linear_model_error(amplitude)
        largest = model_form.linear_model_error(amplitude, model_form.table(column='gap_max'))
    except model_form.ModelFormError as err:
        return f"the linear beam's own error at this deflection is not known: {err}"
    text = (f"the linear beam's own error at this deflection: about {gap:.3%} of the peak "
            f'RMS, {largest:.3%} largest (its tip against a geometrically exact beam, '
            f'{model_form.TABLE})')
    remedy = 'the remedy is the large-deflection effect (scene switch large_deflection)'
    if target <= 0.0:
        return text + f'; an accuracy target below it cannot be met by the linear model: {remedy}'
    if target < gap:
        return text + (f'; the accuracy target {target:.3g} cannot be met by the linear model: '
                       f'{remedy}')
    return text + f'; within the accuracy target {target:.3g}'


_SHAPE_NAMES = {'rectangular': 'rectangular rate pulse',
                'smoothed': 'rate pulse with half-cosine edges',
                'zv': 'ZV-shaped rate pulse', 'zvd': 'ZVD-shaped rate pulse',
                'ei': 'EI-shaped rate pulse', 'sequence': 'sequence'}


def pulse_for_time(model: PlanningModel, angle: float, final_time: float) -> Plan:
    """Rectangular pulse through `angle` in `final_time` s."""
    _check_angle(angle)
    _check_time(final_time, 'final time')
    rate = angle / final_time
    _check_rate(model, rate)
    return _finish(model, 'rectangular', angle, final_time, rate,
                   VelocitySteps((0.0, final_time), (rate, 0.0)))


def pulse_for_rate(model: PlanningModel, angle: float, rate: float) -> Plan:
    """Rectangular pulse through `angle` at `rate` rad/s."""
    _check_angle(angle)
    if not (math.isfinite(rate) and rate > 0.0):
        raise PlanError(f'rate must be a positive finite number of rad/s, got {rate}')
    _check_rate(model, rate)
    return pulse_for_time(model, angle, angle / rate)


def cancelling_pulse(model: PlanningModel, angle: float, mode: int = 1, k: int = 6) -> Plan:
    """Rectangular pulse that leaves `mode` at rest, mode oscillating k times during it."""
    te = cancelling_pulse_time(model, angle, mode, k)
    plan = pulse_for_time(model, angle, te)
    return _replace(plan, cancels=f'mode {mode} (k = {k}: kappa_{mode} te = {2 * k} pi)')


def smoothed_pulse(model: PlanningModel, angle: float, final_time: float, ramp: float = 0.0,
                   mode: int = 1, sample_period: float = 1e-3) -> Plan:
    """
    Plan a pulse with half-cosine edges of `ramp` s, through `angle` in `final_time` s.

    It is sent as steps of `sample_period` s across the edges (the prediction
    is of those).

    ramp = 0 picks 1.5 periods of `mode`: the spectrum of a half-sine burst of
    acceleration of that length is zero at the mode's frequency, so each edge
    leaves the mode (nearly, up to the spin's frequency shift) at rest.
    """
    _check_angle(angle)
    _check_time(final_time, 'final time')
    tuned = ramp == 0.0
    if tuned:
        ramp = 3.0 * math.pi / model.natural_frequency(mode)
    _check_time(ramp, 'ramp')
    if ramp > 0.5 * final_time:
        raise PlanError(f'ramp {ramp:.4g} s is longer than half the final time {final_time:.4g} s')
    _check_time(sample_period, 'sample period')
    _check_points(2 * math.ceil(ramp / sample_period) + 2,
                  f'edges of {ramp:.4g} s sampled every {sample_period:.4g} s')
    smooth = SmoothedPulse(angle, final_time, ramp)
    _check_rate(model, smooth.rate)
    cancels = f'mode {mode} (edges 1.5 of its periods long)' if tuned else ''
    return _finish(model, 'smoothed', angle, final_time, smooth.rate,
                   _staircase(smooth, sample_period), cancels=cancels)


def shaped_pulse(model: PlanningModel, angle: float, final_time: float, mode: int = 1,
                 shaper: str = 'zv') -> Plan:
    """
    Plan a rectangular pulse through `angle`, base length `final_time`, with shaped edges.

    Each edge is split by a ZV, ZVD or EI shaper tuned to `mode`.

    Each step of the staircase lasts half a period of the mode at the spin rate
    of that step, so by the exact solution every edge leaves the mode at rest
    (ZVD additionally tolerates frequency errors; EI leaves a little, see
    shapers.py, and tolerates more).  The plateau rate is
    adjusted so the staircase still turns the hub by exactly `angle`.
    """
    if shaper not in SHAPERS:
        raise PlanError(f'unknown shaper {shaper!r}; choose from {tuple(SHAPERS)}')
    _check_angle(angle)
    _check_time(final_time, 'final time')
    ts = model.time_scale
    fractions = np.cumsum(SHAPERS[shaper])[:-1]       # rate levels inside an edge, as fractions

    def half_period(level_rate):
        kappa = frequency_at_spin(model, mode, level_rate * ts)
        if kappa <= 0.0:
            raise PlanError(f'mode {mode} does not oscillate at {level_rate:.4g} rad/s')
        return math.pi / kappa * ts

    rate = angle / final_time
    for _ in range(50):      # the step lengths depend on the rate: a fixed point, fast
        _check_rate(model, rate)
        up = [half_period(f * rate) for f in fractions]
        down = [half_period(f * rate) for f in fractions[::-1]]
        if final_time < sum(up):
            raise PlanError(f'final time {final_time:.4g} s is shorter than the shaper '
                            f'({sum(up):.4g} s)')
        times, rates = [0.0], [fractions[0] * rate]
        for length, level in zip(up, list(fractions[1:]) + [1.0]):
            times.append(times[-1] + length)
            rates.append(level * rate)
        times.append(final_time)
        rates.append((1.0 - SHAPERS[shaper][0]) * rate)
        for length, level in zip(down, list(fractions[::-1][1:]) + [0.0]):
            times.append(times[-1] + length)
            rates.append(level * rate)
        profile = VelocitySteps(tuple(times), tuple(rates))
        turned = profile.angle(times[-1])
        if abs(turned - angle) <= 1e-14 * angle:
            break
        rate *= angle / turned
    _check_rate(model, rate)
    return _finish(model, shaper, angle, final_time, rate, profile,
                   cancels=f'mode {mode} ({shaper.upper()} shaper)')


def plan_maneuver(model: PlanningModel, angle: float, *, final_time: float = 0.0,
                  rate: float = 0.0, mode: int = 1, k: int = 6, shape: str = 'rectangular',
                  ramp: float = 0.0, sample_period: float = 1e-3) -> Plan:
    """
    One maneuver from the trajectory node's parameters.

    The base pulse length: final_time if given (> 0), else from rate if given,
    else the te that cancels `mode` with index k.  The shape then decides the
    edges: 'smoothed' and the shapers are tuned to `mode`.
    """
    if shape not in SHAPES:
        raise PlanError(f'unknown shape {shape!r}; choose from {SHAPES}')
    for name, value in (('final_time', final_time), ('rate', rate), ('ramp', ramp)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise PlanError(f'{name} must be 0 (derive it) or a positive finite number, '
                            f'got {value}')
    _check_angle(angle)
    if final_time > 0.0:
        te = final_time
    elif rate > 0.0:
        _check_rate(model, rate)
        te = angle / rate
    else:
        te = cancelling_pulse_time(model, angle, mode, k)
    if shape == 'rectangular':
        if final_time == 0.0 and rate == 0.0:
            return cancelling_pulse(model, angle, mode, k)
        return pulse_for_time(model, angle, te)
    if shape == 'smoothed':
        return smoothed_pulse(model, angle, te, ramp, mode, sample_period)
    return shaped_pulse(model, angle, te, mode, shape)


def sequence(plan: Plan, repeat: int = 1, back_and_forth: bool = False,
             dwell: float = 0.0) -> Plan:
    """
    Chain `repeat` copies of `plan`, each `dwell` s after the previous one has stopped.

    back_and_forth reverses every other one.

    A copy that leaves a mode at rest still does so after another: the mode is
    at rest when the next one starts, whatever the dwell (with no dwell,
    back and forth, the reversal's jump is the two edges' sum, same thing).
    """
    if not (isinstance(repeat, (int, np.integer)) and repeat >= 1):
        raise PlanError(f'repeat must be a positive integer, got {repeat!r}')
    if not (math.isfinite(dwell) and dwell >= 0.0):
        raise PlanError(f'dwell must be 0 or a positive number of seconds, got {dwell}')
    if repeat == 1:
        return plan
    period = plan.duration + dwell
    what = f'{repeat} copies of {len(plan.profile.times)} points'
    _check_points(repeat * len(plan.profile.times), what)
    _check_prediction(plan.model, repeat * period, f'{repeat} copies of {period:.4g} s')
    signs = [(-1.0 if back_and_forth and i % 2 else 1.0) for i in range(repeat)]
    profile = _join_steps(plan.profile, signs, period)
    what = (f'{repeat} copies, {dwell:g} s apart'
            + (', every other one reversed' if back_and_forth else ''))
    return _finish(plan.model, plan.shape, plan.angle * sum(signs), plan.final_time, plan.rate,
                   profile, cancels=plan.cancels, composition=what)


# -- internals ------------------------------------------------------------------------
def _check_angle(angle):
    if not (isinstance(angle, (int, float)) and math.isfinite(angle) and angle > 0.0):
        raise PlanError(f'angle must be a positive finite number of radians, got {angle}')
    if angle < MIN_ANGLE:
        raise PlanError(f'angle must be at least {MIN_ANGLE:g} rad, got {angle:g}: a smaller '
                        "turn is below any encoder's resolution, and its rates would vanish "
                        'in the arithmetic')


def _check_time(value, name):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise PlanError(f'{name} must be a positive finite number of seconds, got {value}')


def _check_points(points, what):
    if points > MAX_PROFILE_POINTS:
        raise PlanError(f'{what} make {points} command points, more than the '
                        f'{MAX_PROFILE_POINTS} a plan may send; sample more coarsely or send '
                        'fewer copies')


def _check_prediction(model, duration, what):
    """Refuse a maneuver whose prediction would take more samples or steps than allowed."""
    ts = model.time_scale
    modes = ModalBeam.build(model.beam.nondimensional(), PREDICTION_MODES)
    end = duration / ts + 2.0 * math.pi / modes.frequency[0]
    if model.effects == SIMPLE_FLEXURE:
        count, limit = end / (2.0 * math.pi / modes.frequency[-1] / 12.0), MAX_PREDICTION_SAMPLES
        kind = 'samples of its modal prediction'
    else:
        count, limit = end / (2.0 * math.pi / modes.frequency[0] / 400.0), MAX_SIMULATED_STEPS
        kind = 'steps of its reference simulation'
    if count <= limit and model.grid_points and model.time_step:
        count, limit = end * ts / model.time_step, MAX_SIMULATED_STEPS
        kind = "steps of its prediction in the simulator's grid"
    if count > limit:
        raise PlanError(f'{what}: a maneuver of {duration:.4g} s needs {count:.3g} {kind}, more '
                        f'than the {limit} a plan may take (the longest is about '
                        f'{duration * limit / count:.4g} s); plan a shorter maneuver')


def _check_rate(model, rate):
    limit = model.natural_frequency(1)
    if not abs(rate) < limit:
        raise PlanError(
            f'rate {abs(rate):.4g} rad/s is at or above the first natural frequency '
            f'{limit:.4g} rad/s ({limit / (2 * math.pi):.4g} Hz): '
            'spinning that fast the beam has no bounded solution '
            f'in this model; take a longer final time')


def _replace(plan: Plan, **changes) -> Plan:
    from dataclasses import replace
    return replace(plan, **changes)


def _join_steps(steps: VelocitySteps, signs, period) -> VelocitySteps:
    segments = []     # (start, rate), merged where the rate does not change
    for i, sign in enumerate(signs):
        for t, r in zip(steps.times, steps.rates):
            start, rate = i * period + t, sign * r
            if segments and math.isclose(segments[-1][0], start, rel_tol=0.0,
                                         abs_tol=1e-12 * period):
                segments.pop()        # a zero-length rest between copies
            if segments and segments[-1][1] == rate:
                continue
            segments.append((start, rate))
    times, rates = zip(*segments)
    return VelocitySteps(tuple(times), tuple(rates))


def _staircase(profile: SmoothedPulse, sample_period: float) -> VelocitySteps:
    """
    Turn a smoothed pulse into the steps that are sent.

    Steps of at most sample_period across the ramps, one step for the plateau, the angle exact at
    every knot.
    """
    r, te = profile.ramp, profile.final_time
    pieces = max(1, int(math.ceil(r / sample_period - 1e-9)))
    up = np.linspace(0.0, r, pieces + 1)
    if te > 2 * r:
        knots = np.concatenate([up, te - r + up])
    else:
        knots = np.concatenate([up, te - r + up[1:]])
    angles = np.asarray(profile.angle(knots), dtype=float)
    rates = np.diff(angles) / np.diff(knots)
    return VelocitySteps(tuple(knots.tolist()), tuple(rates.tolist()) + (0.0,))


def _finish(model, shape, angle, final_time, rate, profile: VelocitySteps, cancels='',
            composition='') -> Plan:
    """
    Predict a profile's outcome by the exact modal solution.

    Refuse what the model cannot honour.
    """
    beam, ts = model.beam, model.time_scale
    nd = beam.nondimensional()
    duration = profile.times[-1]
    _check_rate(model, max(abs(r) for r in profile.rates))
    _check_prediction(model, duration, f'{shape} pulse')
    modes = ModalBeam.build(nd, PREDICTION_MODES)
    nd_profile = VelocitySteps(tuple(t / ts for t in profile.times),
                               tuple(r * ts for r in profile.rates))
    # one first-mode period after the stop, so that the ringing's peak is seen;
    # twelve samples per period of the highest mode in the series
    end = duration / ts + 2.0 * math.pi / modes.frequency[0]
    step = 2.0 * math.pi / modes.frequency[-1] / 12.0
    exact = model.effects == SIMPLE_FLEXURE
    if exact:
        source = f'exact solution, {PREDICTION_MODES}-mode series'
        solution = methods.exact_solution(nd, nd_profile, end,
                                          time_step=end / math.ceil(end / step),
                                          n_modes=PREDICTION_MODES, residual_modes=RESIDUAL_MODES)
    else:
        # no closed form with these effects: the scene's model on a fine grid
        reference_step = 2.0 * math.pi / modes.frequency[0] / 400.0
        source = f'finite differences, N = {REFERENCE_GRID // 2}'
        solution = methods.simulate(nd, nd_profile, end, 'fd-staggered',
                                    grid_points=REFERENCE_GRID // 2,
                                    time_step=reference_step, residual_modes=RESIDUAL_MODES,
                                    effects=model.effects)
    tip = np.abs(modes.tip[:RESIDUAL_MODES])
    residual = tuple(float(x) for x in solution.residual * tip * beam.length)
    peak_tip = methods.peak(solution.tip_deflection) * beam.length
    if peak_tip > VALIDITY_LIMIT * beam.length:
        raise PlanError(
            f'the beam would bend {peak_tip / beam.length:.1%} of its length at the tip '
            f'({peak_tip * 1e3:.4g} mm), '
            f'beyond the {VALIDITY_LIMIT:.0%} the linear model is valid for; '
            f'take a longer final time (a slower rate)')
    impulses = tuple((tj, beam.hub_inertia * dv) for tj, dv in profile.jumps())
    torque = solution.hub_torque * beam.torque_scale
    t = solution.t * ts
    if not exact:
        # The grid's torque holds each rate jump's impulse in the step that takes
        # it (Ih * jump / step); between the jumps means without those steps.  A
        # smoothed pulse's staircase is spread over every step already.
        if shape != 'smoothed':
            near = np.zeros(len(t), dtype=bool)
            for tj, _ in profile.jumps():
                near |= np.abs(t - tj) <= 1.5 * reference_step * ts
            torque = torque[~near]
    elif shape == 'smoothed':
        # A staircase's many small impulses are the smooth pulse's hub-inertia torque
        # Ih * acceleration: add it, spread over each step, to the beam's part.
        times = np.asarray(profile.times)
        step = np.clip(np.searchsorted(times, t, side='right') - 1, 1, len(times) - 1)
        rates = np.asarray(profile.rates)
        torque = (torque + beam.hub_inertia * (rates[step] - rates[step - 1])
                  / (times[step] - times[step - 1]))
    grid_residual = ()
    if model.grid_points and model.time_step:
        h = model.time_step / ts
        fd = methods.simulate(nd, nd_profile, duration / ts + 2.0 * math.pi / modes.frequency[0],
                              model.method, grid_points=model.grid_points, time_step=h,
                              residual_modes=RESIDUAL_MODES, effects=model.effects)
        # the grid's mass-normalised shapes have tips close to the exact +-2
        grid_residual = tuple(float(x) for x in fd.residual * tip[:len(fd.residual)] * beam.length)
    return Plan(shape=shape, angle=angle, final_time=final_time, rate=rate, duration=duration,
                grid_residual=grid_residual,
                profile=profile, model=model, cancels=cancels, composition=composition,
                peak_torque=methods.peak(torque), prediction=source,
                edge_impulses=impulses, residual=residual, peak_tip_deflection=peak_tip,
                mode_frequencies=tuple(modes.frequency[:RESIDUAL_MODES] / ts / (2 * math.pi)))
