"""
One interface, several methods: compile a scene's model, simulate a hub profile.

The simulation methods (`METHODS`): each compiles a base.ArmModel that the
plant and the nodes step; all keep every scene effect and both drives.

- "thesis": the thesis's scheme as its program runs it (Appendix A): the
  published matrix with loads at x = i dx and the tip at node N, the
  stiffness averaged between the new and old levels, Simpson's torque.
- "fd-staggered": the same published matrix read as the staggered grid
  it is (tip half a cell past node N), the trapezoidal time weight, and a
  torque quadrature consistent with the discrete mass.
- "fd-ghost": our own ghost-node closure with the trapezoidal weight.
- "hermite", the default: cubic Hermite elements (deflection and slope at
  each node) in the discrete Lagrangian, stepped by the 2-stage
  Gauss-Legendre scheme (model/hermite.py): frequencies converge as dx^4,
  the time error as dt^4, at about the cost of an FD step (docs/numerics.md).
- "hermite-exact": the same elements, each held-rate stretch advanced by
  the exact flow of the semi-discrete model (from the rows' modes, or a
  dense matrix exponential where damping or the axial coupling is on;
  cached per rate), so a piecewise-held drive (the node's rate commands, a
  pulse) has no time error; up to hermite.EXPONENTIAL_MAX_ELEMENTS elements.
  The torque drive keeps the Gauss step.

Not a simulation method: `exact_solution`, the exact modal solution with
n_modes terms.  It is the oracle the methods are measured against: it
solves a prescribed hub profile of simple flexure in closed form, mode by
mode, so it has no state to step, no torque drive and no scene effects.

With the large-deflection effect on, "hermite" compiles the geometrically
exact beam of model/large_deflection.py on the same elements and scheme;
the other methods refuse it (`LARGE_DEFLECTION`).

All work in nondimensional units (thesis eq. 3.2) and return a `Solution`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
import math
import numbers

from flexbeam_sim.model import hermite
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.fd import FDModel
from flexbeam_sim.model.fd import THESIS_BETA
from flexbeam_sim.model.fd import TRAPEZOIDAL_BETA
from flexbeam_sim.model.large_deflection import LargeDeflectionModel
from flexbeam_sim.model.modal import integrate
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import NondimensionalBeam
from flexbeam_sim.model.rigid import RigidModel
from flexbeam_sim.model.transition import drive_profile
import numpy as np

# name -> build(beam, grid_points, time_step, effects=...) -> base.ArmModel (compiled)
METHODS = {
    'thesis': partial(FDModel.build, closure='published', reading='nodal', beta=THESIS_BETA,
                      torque_rule='simpson'),
    'fd-staggered': partial(FDModel.build, closure='published', reading='staggered',
                            beta=TRAPEZOIDAL_BETA),
    'fd-ghost': partial(FDModel.build, closure='ghost', beta=TRAPEZOIDAL_BETA),
    'hermite': hermite.HermiteModel.build,
    'hermite-exact': partial(hermite.HermiteModel.build, held_scheme='exponential'),
}
DEFAULT_METHOD = 'hermite'
# the methods that take the large-deflection effect, and the model each builds for it
# (the FD schemes and the exact held flow are linear in the state)
LARGE_DEFLECTION = {'hermite': LargeDeflectionModel.build}
# methods exact only while the hub rate is held: their torque drive keeps the Gauss
# step, so an accuracy target for a torque-driven scene does not count on them
HELD_EXACT = ('hermite-exact',)
# the finest grid each method takes: beyond it the bending stiffness's rounding
# (it grows as N^4) costs more accuracy than the grid gains.  Hermite keeps its
# held steps in extended precision on fine grids and reaches the node's top of
# range where the platform has an extended long double (docs/numerics.md,
# "Fine grids without rounding loss")
_ROUNDING = ('in double precision its error grows again beyond (the bending stiffness loses '
             'digits as N^4)')
MAX_GRID_POINTS = {
    'thesis': (1000, _ROUNDING), 'fd-staggered': (1000, _ROUNDING), 'fd-ghost': (1000, _ROUNDING),
    'hermite': (2000, 'its extended-precision steps are measured up to it') if hermite.HAS_EXTENDED
    else (500, _ROUNDING + ', and this platform has no extended long double'),
    'hermite-exact': (hermite.EXPONENTIAL_MAX_ELEMENTS,
                      'its held stretches are a dense flow of the whole grid (modes or a '
                      "matrix exponential), whose cost grows as N^3; use method 'hermite' "
                      'above it'),
}


def grid_refusal(method: str, grid_points: int) -> str | None:
    """Give why `grid_points` is refused for `method` (None: accepted)."""
    top, reason = MAX_GRID_POINTS.get(method, (None, ''))
    if top is not None and grid_points > top:
        return (f"grid_points {grid_points} is above {top}, the finest grid of method '{method}': "
                f'{reason} (docs/numerics.md, fine grids)')
    return None


def compile_model(beam: NondimensionalBeam, grid_points: int, time_step: float,
                  method: str = DEFAULT_METHOD, effects: Effects = SIMPLE_FLEXURE):
    """Compile the beam's model by `method` (nondimensional time step) with `effects`."""
    if method not in METHODS:
        raise ValueError(f'unknown method {method!r}; choose from {tuple(METHODS)}')
    refusal = grid_refusal(method, grid_points) \
        if isinstance(grid_points, numbers.Integral) else None
    if refusal is not None:
        raise ValueError(refusal)
    if effects.large_deflection:
        if method not in LARGE_DEFLECTION:
            raise ValueError(f"method '{method}' does not take effects.large_deflection (its "
                             'model is linear in the beam state); use method '
                             f"{' or '.join(repr(m) for m in LARGE_DEFLECTION)}")
        return LARGE_DEFLECTION[method](beam, grid_points, time_step, effects=effects)
    return METHODS[method](beam, grid_points, time_step, effects=effects)


def compile_scene(scene, grid_points: int, time_step: float, method: str = DEFAULT_METHOD):
    """
    Compile the model of a scene (scene.Scene) at a nondimensional time step.

    The method's model built from the effects that are on, or the rigid arm.
    """
    beam = scene.beam.nondimensional()
    if not scene.effects.flexure:
        if not (isinstance(time_step, (int, float)) and np.isfinite(time_step) and time_step > 0):
            raise ValueError(f'time_step must be positive and finite, got {time_step!r}')
        effects = scene.compiled_effects()
        rigid = beam.rigid_inertia + effects.payload_mass * (beam.hub_radius + 1.0) ** 2 \
            + effects.payload_inertia
        return RigidModel(rigid, float(time_step))
    first = None
    if scene.effects.damping_ratio > 0.0:
        first = float(compile_model(beam, grid_points, time_step, method,
                                    scene.undamped().compiled_effects()).natural_frequencies(1)[0])
    return compile_model(beam, grid_points, time_step, method, scene.compiled_effects(first))


@dataclass(frozen=True)
class SceneFrequencies:
    """
    A scene's model's natural frequencies (nondimensional), both hubs, labelled.

    `clamped`: the hub held (a prescribed hub rate, the thesis's case);
    `free`: the hub turning freely (a torque drive: only the beam's root
    moment and shear act on it).  `driven` is the one the scene's drive rings.
    """

    drive: str
    clamped: np.ndarray
    free: np.ndarray

    @property
    def driven(self) -> np.ndarray:
        return self.free if self.drive == 'torque' else self.clamped


def scene_frequencies(scene, model, count: int, spin: float = 0.0) -> SceneFrequencies:
    """Give the first `count` frequencies of a compiled scene's model with either hub."""
    return SceneFrequencies(scene.drive, model.natural_frequencies(count, spin),
                            model.natural_frequencies(count, spin, hub='free'))


@dataclass
class Solution:
    method: str
    t: np.ndarray
    tip_deflection: np.ndarray
    hub_torque: np.ndarray      # smooth part for the exact solution; one-step impulses for FD
    theta: np.ndarray
    root_moment: np.ndarray
    residual: np.ndarray | None = None   # modal amplitudes at the end (first modes)
    model: object = None
    linear_steps: int = 0      # steps taken by products (model/transition.py's rule)


def simulate(beam: NondimensionalBeam, profile, end_time: float, method: str = DEFAULT_METHOD, *,
             grid_points: int = 20, time_step: float, residual_modes: int = 4, progress=None,
             effects: Effects = SIMPLE_FLEXURE) -> Solution:
    """
    Run `profile` from t = 0 to end_time by `method` with the scene `effects`.

    `progress(fraction)` is called now and then on long runs.
    """
    model = compile_model(beam, grid_points, time_step, method, effects)
    steps = int(round(end_time / time_step))
    run = drive_profile(model, profile, steps, progress)
    return Solution(method, np.arange(steps + 1) * time_step, run.tip, run.torque, run.theta,
                    run.root, model.mode_amplitudes(run.state, residual_modes), model,
                    run.linear_steps)


def exact_solution(beam: NondimensionalBeam, profile, end_time: float,
                   time_step: float | None = None, n_modes: int = 8,
                   residual_modes: int = 4) -> Solution:
    """
    Solve by the oracle: the exact modal solution of simple flexure with n_modes terms.

    At steps of `time_step` (or 1000 points if none is given).
    """
    return _simulate_modal(beam, profile, end_time, time_step, n_modes, residual_modes)


def _simulate_modal(beam, profile, end_time, time_step, n_modes, residual_modes):
    modes = ModalBeam.build(beam, n_modes)
    count = int(round(end_time / time_step)) + 1 if time_step else 1001
    t = np.linspace(0.0, end_time, count)
    response = integrate(modes, profile, t)
    rate = np.asarray(profile.velocity(t), dtype=float)
    accel = np.asarray(profile.acceleration(t), dtype=float)
    kappa2 = modes.frequency[:, None] ** 2 - rate[None, :] ** 2
    q, qd = response.q, response.q_dot
    q_accel = -kappa2 * q - modes.load[:, None] * accel[None, :]
    inertia = beam.rigid_inertia + np.sum(q * q, axis=0)
    torque = inertia * accel + 2.0 * rate * np.sum(q * qd, axis=0) + modes.load @ q_accel
    root = beam.slenderness * (modes.shapes([0.0], derivative=2)[:, 0] @ q)
    theta = np.asarray(profile.angle(t), dtype=float)
    residual = response.residual_amplitude()[:residual_modes]
    return Solution('modal', t, response.tip_deflection, torque, theta, root, residual, modes)


def fd_modes(model: FDModel, count: int, spin: float = 0.0):
    """
    Give the natural frequencies and mass-normalised shapes of the discrete beam.

    The hub is held at the constant rate `spin` (nondimensional): K + spin^2 S.
    """
    return model.modes(count, spin)


def fd_residual_amplitudes(model, state, count: int) -> np.ndarray:
    """Give each first discrete mode's free-vibration amplitude (ArmModel.mode_amplitudes)."""
    return model.mode_amplitudes(state, count)


def fd_cancelling_final_time(model_factory, angle: float, k: int, mode: int = 1) -> float:
    """
    Give the te that cancels `mode` in the FD model itself.

    From its own discrete natural frequency: the continuous formula of thesis
    eq. 4.15 applied to the discrete beam's frequency.
    """
    from flexbeam_sim.model.modal import cancelling_final_time
    frequency = model_factory(1.0).natural_frequencies(mode)
    return cancelling_final_time(float(frequency[mode - 1]), angle, k)


def peak(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.nanmax(np.abs(values)))


def relative_error(values, reference) -> tuple[float, float]:
    """Largest and RMS difference, relative to the reference's peak."""
    diff = np.asarray(values) - np.asarray(reference)
    scale = peak(reference)
    return float(np.nanmax(np.abs(diff)) / scale), float(math.sqrt(np.nanmean(diff ** 2)) / scale)
