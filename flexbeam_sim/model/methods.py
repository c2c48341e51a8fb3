"""One interface, several methods: simulate a hub profile on the beam.

- "thesis": the thesis's scheme as its program runs it (Appendix A): the
  published matrix with loads at x = i dx and the tip at node N, the
  stiffness averaged between the new and old levels, Simpson's torque.
- "fd": our default: the same published matrix read as the staggered grid
  it is (tip half a cell past node N), the trapezoidal time weight, and a
  torque quadrature consistent with the discrete mass.
- "fd-ghost": our own ghost-node closure with the trapezoidal weight.
- "modal": the exact modal solution with n_modes terms (the oracle).

All work in nondimensional units (SPEC §3) and return a `Solution`.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
import math

from flexbeam_sim.model.fd import Effects
from flexbeam_sim.model.fd import FDModel
from flexbeam_sim.model.fd import SIMPLE_FLEXURE
from flexbeam_sim.model.fd import THESIS_BETA
from flexbeam_sim.model.fd import TRAPEZOIDAL_BETA
from flexbeam_sim.model.modal import integrate
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import NondimensionalBeam
from flexbeam_sim.model.rigid import RigidModel
import numpy as np

FD_METHODS = {
    'thesis': dict(closure='published', reading='nodal', beta=THESIS_BETA, torque_rule='simpson'),
    'fd': dict(closure='published', reading='staggered', beta=TRAPEZOIDAL_BETA),
    'fd-ghost': dict(closure='ghost', beta=TRAPEZOIDAL_BETA),
}
METHODS = tuple(FD_METHODS) + ('modal',)
DEFAULT_METHOD = 'fd'


def compile_fd(beam: NondimensionalBeam, grid_points: int, time_step: float,
               method: str = DEFAULT_METHOD, effects: Effects = SIMPLE_FLEXURE) -> FDModel:
    if method not in FD_METHODS:
        raise ValueError(f'unknown finite-difference method {method!r}; choose from {tuple(FD_METHODS)}')
    return FDModel.compile(beam, grid_points, time_step, effects=effects, **FD_METHODS[method])


def compile_scene(scene, grid_points: int, time_step: float, method: str = DEFAULT_METHOD):
    """The model of a scene (scene.Scene), nondimensional time step: an FD
    model built from the effects that are on, or the rigid arm."""
    beam = scene.beam.nondimensional()
    if not scene.flexure:
        if not (isinstance(time_step, (int, float)) and np.isfinite(time_step) and time_step > 0):
            raise ValueError(f'time_step must be positive and finite, got {time_step!r}')
        effects = scene.effects()
        rigid = beam.rigid_inertia + effects.payload_mass * (beam.hub_radius + 1.0) ** 2 \
            + effects.payload_inertia
        return RigidModel(rigid, float(time_step))
    first = None
    if scene.damping_ratio > 0.0:
        undamped = replace(scene, damping_ratio=0.0)
        first = float(fd_modes(compile_fd(beam, grid_points, time_step, method,
                                          undamped.effects()), 1)[0][0])
    return compile_fd(beam, grid_points, time_step, method, scene.effects(first))


@dataclass
class Solution:
    method: str
    t: np.ndarray
    tip_deflection: np.ndarray
    hub_torque: np.ndarray      # smooth part for "modal"; one-step impulses for FD
    theta: np.ndarray
    root_moment: np.ndarray
    residual: np.ndarray | None = None   # modal amplitudes at the end (first modes)
    model: object = None


def simulate(beam: NondimensionalBeam, profile, end_time: float, method: str = DEFAULT_METHOD, *,
             grid_points: int = 20, time_step: float | None = None, n_modes: int = 8,
             residual_modes: int = 4, progress=None, effects: Effects = SIMPLE_FLEXURE) -> Solution:
    """Run `profile` from t = 0 to end_time (FD methods with the scene `effects`).

    FD methods step at `time_step`; "modal" evaluates at the same times (or
    1000 points if no step is given).  `progress(fraction)` is called now
    and then on long runs.
    """
    if method == 'modal':
        if effects != SIMPLE_FLEXURE:
            raise ValueError('the modal solution is for simple flexure; use an FD method for other effects')
        return _simulate_modal(beam, profile, end_time, time_step, n_modes, residual_modes)
    if time_step is None:
        raise ValueError('FD methods need a time_step')
    model = compile_fd(beam, grid_points, time_step, method, effects)
    steps = int(round(end_time / time_step))
    angles = profile.angle(np.arange(1, steps + 1) * time_step)
    state = model.initial_state()
    tip = np.empty(steps + 1)
    torque = np.empty(steps + 1)
    root = np.empty(steps + 1)
    tip[0], root[0] = model.tip_deflection(state), model.root_moment(state)
    every = max(1, steps // 20)
    for j in range(steps):
        torque[j] = model.step_angle(state, angles[j])
        tip[j + 1] = model.tip_deflection(state)
        root[j + 1] = model.root_moment(state)
        if progress is not None and j % every == 0:
            progress(j / steps)
    torque[steps] = np.nan     # needs a level beyond the run
    t = np.arange(steps + 1) * time_step
    theta = np.concatenate([[0.0], angles])
    residual = fd_residual_amplitudes(model, state, residual_modes)
    return Solution(method, t, tip, torque, theta, root, residual, model)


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
    """Natural frequencies and mass-normalised shapes of the discrete beam,
    hub held at the constant rate `spin` (nondimensional): K + spin^2 S."""
    from scipy.linalg import eigh
    count = min(count, model.mass.n)
    stiffness = model.stiffness.to_dense() + spin ** 2 * model.spin.to_dense()
    w2, shapes = eigh(stiffness, model.mass.to_dense(), subset_by_index=(0, count - 1))
    return np.sqrt(np.maximum(w2, 0.0)), shapes     # 0 for a mode the spin has made unstable


def fd_residual_amplitudes(model: FDModel, state, count: int) -> np.ndarray:
    """Free-vibration amplitude sqrt(q^2 + (q'/w)^2) of each of the first
    discrete modes, from the state's two levels (meaningful once the hub is
    at rest).  The shapes are mass-normalised, the discrete form of the
    exact modes' int Phi^2 = 1, so the amplitudes compare directly."""
    frequency, shapes = fd_modes(model, count)
    v_mid = 0.5 * (state.v + state.v_prev)
    v_rate = (state.v - state.v_prev) / model.time_step
    q = shapes.T @ model.mass.matvec(v_mid)
    qd = shapes.T @ model.mass.matvec(v_rate)
    return np.hypot(q, qd / frequency)


def fd_cancelling_final_time(model_factory, angle: float, k: int, mode: int = 1) -> float:
    """te that cancels `mode` in the FD model itself, from its own discrete
    natural frequency (the continuous formula of thesis eq. 4.15 applied to
    the discrete beam's frequency)."""
    from flexbeam_sim.model.modal import cancelling_final_time
    frequency, _ = fd_modes(model_factory(1.0), mode)
    return cancelling_final_time(float(frequency[mode - 1]), angle, k)


def peak(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.nanmax(np.abs(values)))


def relative_error(values, reference) -> tuple[float, float]:
    """Largest and RMS difference, relative to the reference's peak."""
    diff = np.asarray(values) - np.asarray(reference)
    scale = peak(reference)
    return float(np.nanmax(np.abs(diff)) / scale), float(math.sqrt(np.nanmean(diff ** 2)) / scale)
