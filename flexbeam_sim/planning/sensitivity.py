"""
How a plan's residual vibration degrades when the beam's frequency is off.

The insensitivity curve of Singer & Seering 1990: the vibration a maneuver
leaves in the mode it was designed for, when the true frequency of that
mode is (1 + error) times the one planned for, as a fraction of what the
unshaped pulse leaves.

The true beam is the planned one with its bending stiffness scaled by
(1 + error)^2: the mode shapes and load factors stay, every natural
frequency scales by (1 + error), and the spin's softening stays, so in
the turning frame kappa^2 = (1 + error)^2 w^2 - c rate^2.  c is 1 for simple
flexure (the exact modal solution); with other effects it is read off the
planning model's kappa at the plan's rate.  The mode is then a harmonic
oscillator with a kick -rate jump at each rate step; propagating it in
closed form segment by segment gives the residual for many errors at once.

"The unshaped pulse's residual" is that of a rectangular pulse at the same
plateau rate in its worst phase: 2 rate / w (in modal units), the
envelope of every unshaped pulse at that rate.  It is scaled to metres of
tip amplitude by the planning model (the same factor as the planner's
`residual`).

Also `robust_plan`: the cheapest shape and k whose residual stays under a
threshold across a band of frequency errors.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
from functools import lru_cache
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.planning import planner
from flexbeam_sim.planning.planner import PlanError
import numpy as np

REPORTED_ERRORS = (-0.10, -0.05, 0.05, 0.10)   # the frequency errors the printed plan shows
BAND_LEVEL = 0.05          # the band is where the residual stays under this fraction
LARGEST_ERROR = 0.5        # the band is searched within +-50 %
ROBUST_K_MAX = 12          # the largest k the robust search tries
BAND_SAMPLES = 201         # frequency errors checked across a robust band
SOFTENING_RATE = 1e-2     # slowest rate, per unit of the frequency, the softening is measured at
REFINE, REFINE_ROUNDS = 31, 3   # a band edge is narrowed to 1/32^3 of the search step


@dataclass(frozen=True)
class Sensitivity:
    """A plan's residual at some frequency errors (fractions, 0.05 = +5 %)."""

    errors: np.ndarray
    fraction: np.ndarray      # of the unshaped pulse's residual at each error
    amplitude: np.ndarray     # m, tip amplitude of the mode's vibration at each error


def residual_fraction(plan: planner.Plan, errors, mode: int = 1) -> np.ndarray:
    """Residual of `mode` after `plan` over the unshaped pulse's, at each frequency error."""
    errors = np.atleast_1d(np.asarray(errors, dtype=float))
    if np.any(errors <= -1.0) or not np.all(np.isfinite(errors)):
        raise PlanError('frequency errors must be finite and above -100 %')
    model, ts = plan.model, plan.model.time_scale
    w0 = planner.frequency_at_spin(model, mode, 0.0)
    softening = _softening(model, mode, plan.rate * ts)
    scale = 1.0 + errors
    times = np.asarray(plan.profile.times) / ts
    rates = np.asarray(plan.profile.rates) * ts
    q = np.zeros_like(errors)
    q_dot = np.zeros_like(errors)
    previous = 0.0
    for i, rate in enumerate(rates):
        q_dot = q_dot - (rate - previous)       # the kick of a rate jump (load factor 1)
        previous = rate
        if i + 1 == len(rates):
            break
        kappa2 = (scale * w0) ** 2 - softening * rate * rate
        if np.any(kappa2 <= 0.0):
            raise PlanError(f'at {rate / ts:.4g} rad/s mode {mode} would not oscillate for '
                            f'frequency errors down to {errors.min():+.0%}')
        kappa = np.sqrt(kappa2)
        span = times[i + 1] - times[i]
        c, s = np.cos(kappa * span), np.sin(kappa * span)
        q, q_dot = q * c + q_dot / kappa * s, -q * kappa * s + q_dot * c
    w = scale * w0
    amplitude = np.hypot(q, q_dot / w)
    unshaped = 2.0 * abs(plan.rate) * ts / w
    return amplitude / unshaped


def sensitivity(plan: planner.Plan, errors, mode: int = 1) -> Sensitivity:
    """Return the residual fraction and tip amplitude (m) at each frequency error."""
    errors = np.atleast_1d(np.asarray(errors, dtype=float))
    fraction = residual_fraction(plan, errors, mode)
    unshaped = unshaped_residual_per_rate(plan.model, mode) * abs(plan.rate) / (1.0 + errors)
    return Sensitivity(errors, fraction, fraction * unshaped)


def band_width(plan: planner.Plan, level: float = BAND_LEVEL, mode: int = 1) -> tuple:
    """
    Return the band of frequency errors around 0 where the residual stays low.

    (lowest, highest) error inside which the residual stays under `level` of
    the unshaped one; (0, 0) if it is above already at 0.
    """
    if residual_fraction(plan, [0.0], mode)[0] >= level:
        return 0.0, 0.0
    step = 5e-4
    ladder = np.arange(1, int(LARGEST_ERROR / step) + 1) * step
    above = residual_fraction(plan, np.concatenate([-ladder, ladder]), mode) >= level
    brackets = []           # (inside, outside) of each side's first crossing; None: none
    for sign, crossed in ((-1.0, above[:len(ladder)]), (1.0, above[len(ladder):])):
        first = np.nonzero(crossed)[0]
        if not len(first):
            brackets.append(None)
            continue
        inside = sign * ladder[first[0] - 1] if first[0] else 0.0
        brackets.append((inside, sign * ladder[first[0]]))
    # narrow both crossings together, REFINE points a round, to well below the ladder's step
    for _ in range(REFINE_ROUNDS):
        open_ = [b for b in brackets if b is not None]
        if not open_:
            break
        fractions = np.linspace(0.0, 1.0, REFINE + 2)[1:-1]
        points = np.concatenate([a + fractions * (b - a) for a, b in open_])
        over = (residual_fraction(plan, points, mode) >= level).reshape(len(open_), REFINE)
        narrowed = []
        for (a, b), row in zip(open_, over):
            inner = [a] + list(a + fractions * (b - a))
            hit = np.nonzero(row)[0]
            j = hit[0] if len(hit) else REFINE
            narrowed.append((inner[j], a + fractions[j] * (b - a) if j < REFINE else b))
        it = iter(narrowed)
        brackets = [None if b is None else next(it) for b in brackets]
    return tuple(sign * LARGEST_ERROR if b is None else b[0]
                 for sign, b in zip((-1.0, 1.0), brackets))


def worst_fraction(plan: planner.Plan, band: float, mode: int = 1) -> float:
    """Largest residual fraction for frequency errors across [-band, +band]."""
    return float(np.max(residual_fraction(plan, np.linspace(-band, band, BAND_SAMPLES), mode)))


def unshaped_residual_per_rate(model: planner.PlanningModel, mode: int = 1) -> float:
    """
    Return the unshaped pulse's residual tip amplitude (m) per rad/s of plateau rate.

    In its worst phase, on the planning model (the same scale as Plan.residual).
    """
    return _unshaped_per_rate(model.beam, model.effects, mode)


@lru_cache(maxsize=64)
def _unshaped_per_rate(beam, effects, mode) -> float:
    nd = beam.nondimensional()
    modes = ModalBeam.build(nd, max(mode, planner.RESIDUAL_MODES))
    tip = abs(modes.tip[mode - 1]) * beam.length
    if effects == SIMPLE_FLEXURE:
        return 2.0 * abs(modes.load[mode - 1]) / modes.frequency[mode - 1] * tip * beam.time_scale
    # no closed form: a slow pulse half a period long on the planner's reference grid
    model = planner.PlanningModel(beam, effects=effects)
    w = planner.frequency_at_spin(model, mode, 0.0)
    rate = 1e-3 * w
    te = math.pi / w
    step = te / 400.0
    end = te + 2.0 * math.pi / w
    solution = methods.simulate(nd, VelocitySteps((0.0, te), (rate, 0.0)), end, 'fd-staggered',
                                grid_points=planner.REFERENCE_GRID // 2, time_step=step,
                                residual_modes=mode, effects=effects)
    return float(solution.residual[mode - 1]) * tip / rate * beam.time_scale


def _softening(model, mode, rate) -> float:
    """C in kappa^2 = w^2 - c rate^2 for the planning model, at the nondimensional `rate`."""
    if model.effects == SIMPLE_FLEXURE and not (model.grid_points and model.time_step):
        return 1.0
    if rate == 0.0:
        return 1.0
    w0 = planner.frequency_at_spin(model, mode, 0.0)
    # the law is quadratic at small rates: measured at a slower one, the frequency's change
    # is lost in the eigensolver's round-off (and the rate's square may underflow)
    rate = max(abs(rate), SOFTENING_RATE * w0)
    kappa = planner.frequency_at_spin(model, mode, rate)
    return (w0 * w0 - kappa * kappa) / (rate * rate)


# -- the printed comparison ---------------------------------------------------------------
@dataclass(frozen=True)
class ShapeRow:
    """One shape planned with the node's settings, and how robust it is."""

    shape: str
    plan: planner.Plan | None
    refusal: str = ''
    at_errors: Sensitivity | None = None
    band: tuple = (0.0, 0.0)


def compare_shapes(model: planner.PlanningModel, angle: float, *, final_time: float = 0.0,
                   rate: float = 0.0, mode: int = 1, k: int = 6, ramp: float = 0.0,
                   sample_period: float = 1e-3, errors=REPORTED_ERRORS) -> list:
    """Every shape planned with the same settings, its residual at `errors` and its band."""
    rows = []
    for shape in planner.SHAPES:
        try:
            plan = planner.plan_maneuver(model, angle, final_time=final_time, rate=rate, mode=mode,
                                         k=k, shape=shape, ramp=ramp, sample_period=sample_period)
        except PlanError as err:
            rows.append(ShapeRow(shape, None, refusal=str(err)))
            continue
        rows.append(ShapeRow(shape, plan, at_errors=sensitivity(plan, errors, mode),
                             band=band_width(plan, BAND_LEVEL, mode)))
    return rows


def describe_comparison(rows, mode: int = 1) -> str:
    """Format the table the trajectory node prints under its plan."""
    errors = next((r.at_errors.errors for r in rows if r.at_errors is not None), REPORTED_ERRORS)
    band_head = f'band < {BAND_LEVEL:.0%}'
    head = ''.join(f'{e:+.0%}'.rjust(19) for e in errors)
    lines = [f'  robustness to a frequency error of mode {mode} (exact solution; tip amplitude, '
             "% of the unshaped pulse's residual):",
             f'    {"shape":12s}{"duration":>10s}{head}  {band_head:>18s}']
    for row in rows:
        if row.plan is None:
            lines.append(f'    {row.shape:12s}{"refused":>10s}  {row.refusal[:80]}')
            continue
        cells = ''.join(f'{a:9.2e} m {f:5.1%}'.rjust(19)
                        for a, f in zip(row.at_errors.amplitude, row.at_errors.fraction))
        lo, hi = row.band
        band = f'{hi - lo:.1%} ({lo:+.1%}..{hi:+.1%})'
        lines.append(f'    {row.shape:12s}{row.plan.duration:9.3f}s{cells}  {band:>18s}')
    return '\n'.join(lines)


# -- the robust choice ----------------------------------------------------------------
def robust_plan(model: planner.PlanningModel, angle: float, band: float, threshold: float, *,
                final_time: float = 0.0, rate: float = 0.0, mode: int = 1, ramp: float = 0.0,
                sample_period: float = 1e-3, shapes=planner.SHAPES,
                k_max: int = ROBUST_K_MAX) -> planner.Plan:
    """
    Plan the shortest maneuver that stays under `threshold` across the band.

    The shape, and k unless final_time or rate fix te, whose residual of
    `mode` stays under `threshold` of the unshaped pulse's for frequency
    errors in [-band, +band].
    """
    if not (isinstance(band, (int, float)) and math.isfinite(band) and 0.0 <= band < 0.9):
        raise PlanError(f'band must be a fraction between 0 and 0.9 (0.05 = +-5 %), got {band}')
    if not (isinstance(threshold, (int, float)) and math.isfinite(threshold)
            and 0.0 < threshold <= 1.0):
        raise PlanError(f'threshold must be a fraction in (0, 1] (0.05 = 5 %), got {threshold}')
    unknown = [s for s in shapes if s not in planner.SHAPES]
    if unknown:
        raise PlanError(f'unknown shape {unknown[0]!r}; choose from {planner.SHAPES}')
    fixed = final_time > 0.0 or rate > 0.0
    ks = (1,) if fixed else range(1, k_max + 1)
    # cheapest first by the duration each would have without the spin's shift, so the
    # first plan that passes is (within that shift) the shortest; check the near ties
    period = 2.0 * math.pi / model.natural_frequency(mode)
    extra = {'rectangular': 0.0, 'smoothed': 0.0, 'zv': 0.5, 'zvd': 1.0, 'ei': 1.0}
    candidates = []
    for k in ks:
        try:
            te = final_time if final_time > 0.0 else angle / rate if rate > 0.0 else \
                planner.cancelling_pulse_time(model, angle, mode, k)
        except PlanError:
            continue
        candidates += [(te + extra[s] * period, planner.SHAPES.index(s), k) for s in shapes]
    best, tried = None, []
    for estimate, index, k in sorted(candidates):
        shape = planner.SHAPES[index]
        if best is not None and estimate > best.duration + 0.05 * period:
            break
        try:
            plan = planner.plan_maneuver(model, angle, final_time=final_time, rate=rate, mode=mode,
                                         k=k, shape=shape, ramp=ramp, sample_period=sample_period)
        except PlanError:
            continue
        worst = worst_fraction(plan, band, mode)
        tried.append((worst, shape, k))
        # a near tie (the spin's shift) goes to the simpler shape, earlier in SHAPES
        if worst <= threshold and (best is None or plan.duration < best.duration * (1 - 1e-3)):
            best = replace(plan, cancels=plan.cancels + (
                f'; chosen as the shortest keeping mode {mode} under {threshold:.1%} of the '
                f"unshaped pulse's residual for frequency errors within +-{band:.1%} "
                f'(worst {worst:.2%}{"" if fixed else f", k = {k}"})'))
    if best is None:
        closest = min(tried, default=None)
        hint = (f'; the closest was {closest[1]}' + ('' if fixed else f' with k = {closest[2]}')
                + f' at {closest[0]:.1%}') if closest else ''
        raise PlanError(f'no shape keeps mode {mode} under {threshold:.1%} of the unshaped '
                        f'residual across +-{band:.1%}' + ('' if fixed else f' with k <= {k_max}')
                        + hint + '; widen the threshold or narrow the band')
    return best
