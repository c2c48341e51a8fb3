"""
The Hermite element model and its Gauss-Legendre steps, against independent oracles.

Observed orders of convergence of the frequencies for each effect
(test/oracles.py), the time scheme's phase error (the exact power balance is in
test_model_effects.py, over every method),
the torque drive against the velocity drive, stability at large steps,
velocity jumps between steps, the held-rate transition advance, and the
banded steps at a fine grid against the stage systems solved dense.
"""
import dataclasses
import math
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.gauss_legendre import A as STAGE_ROOT
from flexbeam_sim.model.gauss_legendre import ALPHA
from flexbeam_sim.model.gauss_legendre import phase_error_per_period
from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.hermite import TORQUE_PASSES
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_response as exact_pulse
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.model.transition import pieces_of_step
import numpy as np
import oracles
import pytest

THESIS = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'thesis.yaml')
BEAM = THESIS.beam.nondimensional()
W1 = oracles.cantilever_beta(1)[0] ** 2 * math.sqrt(BEAM.slenderness)
PERIOD = 2 * math.pi / W1


def _frequencies(effects, count, n, beam=BEAM, spin=0.0):
    return HermiteModel.build(beam, n, 1.0, effects=effects).modes(count, spin)[0]


def _orders(errors_coarse, errors_fine):
    return np.log2(np.abs(errors_coarse) / np.abs(errors_fine))


def _observed_order(effects, exact, count, beam=BEAM, spin=0.0, grids=(8, 16)):
    coarse = _frequencies(effects, count, grids[0], beam, spin) / exact - 1
    fine = _frequencies(effects, count, grids[1], beam, spin) / exact - 1
    return _orders(coarse, fine), fine


def test_simple_flexure_frequencies_converge_at_fourth_order():
    exact = oracles.cantilever_beta(4) ** 2 * math.sqrt(BEAM.slenderness)
    order, fine = _observed_order(Effects(), exact, 4, grids=(8, 16))
    assert np.all(order > 3.8), order
    assert np.all(fine > 0)          # a consistent mass: the frequencies come from above
    # at the default grid the first four are closer than 2e-4
    assert np.abs(_frequencies(Effects(), 4, 20) / exact - 1).max() < 2e-4


def test_rotary_inertia_frequencies_converge_at_fourth_order():
    s = 1e-3                         # a stubby beam, so rotary inertia matters
    beam = dataclasses.replace(BEAM, slenderness=s)
    exact = np.asarray(oracles.rayleigh_cantilever_frequencies(s, 3))
    order, _ = _observed_order(Effects(rotary_inertia=True), exact, 3, beam)
    assert np.all(order > 3.8), order


@pytest.mark.parametrize('mu,j', [(1.0, 0.0), (1.5, 0.05)])
def test_payload_frequencies_converge_at_fourth_order(mu, j):
    exact = np.asarray(oracles.tip_mass_cantilever_frequencies(BEAM.slenderness, mu, j, 3))
    # the oracle's roots carry about 1e-8: the coarse pair stays above that
    order, fine = _observed_order(Effects(payload_mass=mu, payload_inertia=j), exact, 3,
                                  grids=(4, 8))
    assert np.all(order > 3.8), order
    assert np.abs(fine).max() < 2e-3


@pytest.mark.parametrize('hub_radius,spin_ratio', [(0.0, 10.0), (None, 1.5), (None, 10.0)])
def test_stiffened_frequencies_converge_at_fourth_order(hub_radius, spin_ratio):
    """In-plane frequencies at steady spin; spin_ratio in units of sqrt(EI/(rho A L^4))."""
    beam = BEAM if hub_radius is None else dataclasses.replace(BEAM, hub_radius=hub_radius)
    spin = spin_ratio * math.sqrt(beam.slenderness)
    exact = np.asarray(oracles.rotating_cantilever_frequencies(
        beam.slenderness, spin, beam.hub_radius, 2, in_plane=True))
    effects = Effects(centrifugal_stiffening=True)
    order, fine = _observed_order(effects, exact, 2, beam, spin)
    assert np.all(order > 3.7), order
    assert abs(fine[0]) < 1e-4


def test_stiffened_in_plane_frequency_at_high_spin_converges_to_the_published_value():
    """
    Mu = 50 on a hub of radius 0: sqrt(flap^2 - mu^2) with flap = 51.0805 (issue 10).

    The in-plane frequency is a small difference of large terms there; the
    series oracle loses its digits, so the published flapwise value is the
    reference and the order is observed from the model's own successive grids.
    """
    beam = dataclasses.replace(BEAM, hub_radius=0.0)
    scale = math.sqrt(beam.slenderness)
    expected = math.sqrt(51.0805 ** 2 - 50.0 ** 2) * scale
    effects = Effects(centrifugal_stiffening=True)
    f = [_frequencies(effects, 1, n, beam, 50.0 * scale)[0] for n in (20, 32, 64, 128)]
    assert f[0] == pytest.approx(expected, rel=5e-3)      # the default grid: within 0.5 %
    assert f[-1] == pytest.approx(expected, rel=5e-4)
    assert math.log2((f[1] - f[2]) / (f[2] - f[3])) > 3.5


def test_extension_axial_frequencies_converge_faster_than_fourth_order():
    """The clamped-free rod: w_k = (k - 1/2) pi with EA = rho A = L = 1 in these units."""
    effects = Effects(extension=True)
    exact = (np.arange(1, 4) - 0.5) * math.pi
    found = []
    for n in (4, 8):
        model = HermiteModel.build(BEAM, n, 1.0, effects=effects)
        w, shapes = model.modes(model.mass.n)
        # a mode is axial when its kinetic energy sits on the axial unknowns
        mass_shapes = model.mass.to_dense() @ shapes
        share = np.zeros(len(w))
        axial_rows = np.setdiff1d(np.arange(model.mass.n),
                                  np.concatenate([model.deflection_index, model.slope_index]))
        share = np.sum(shapes[axial_rows] * mass_shapes[axial_rows], axis=0)
        found.append(w[share > 0.5][:3] / exact - 1)
    assert np.all(_orders(*found) > 3.8), _orders(*found)
    # the bending frequencies are those of simple flexure
    bend = _frequencies(effects, 3, 8)
    assert np.allclose(bend, _frequencies(Effects(), 3, 8), rtol=1e-12)


def _damped_rates(eta, n):
    model = HermiteModel.build(BEAM, n, 1.0, effects=Effects(damping=eta))
    m, k, c = (getattr(model, a).to_dense() for a in ('mass', 'stiffness', 'damping'))
    size = len(m)
    # first-order form: eigenvalues -sigma +- i w_d
    big = np.block([[np.zeros((size, size)), np.eye(size)],
                    [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    lam = np.linalg.eigvals(big)
    lam = lam[lam.imag > 0]
    return lam[np.argsort(lam.imag)][:3]


def test_damping_decay_rates_converge_at_fourth_order():
    eta = 0.02 / W1 * 2              # zeta = 2 % on the first mode
    w = oracles.cantilever_beta(3) ** 2 * math.sqrt(BEAM.slenderness)
    sigma, wd = oracles.kelvin_voigt_decay(eta, w)
    coarse, fine = (_damped_rates(eta, n) for n in (4, 8))
    assert np.all(_orders(-coarse.real / sigma - 1, -fine.real / sigma - 1) > 3.5)
    assert np.all(_orders(coarse.imag / wd - 1, fine.imag / wd - 1) > 3.5)


@pytest.mark.parametrize('mode', [1, 2, 3, 4])
def test_phase_error_per_period_is_fourth_order_and_small_at_the_default_step(mode):
    """A free mode at rest hub, stepped: its period against the exact one."""
    model_fine = HermiteModel.build(BEAM, 20, 1.0)
    w = model_fine.modes(4)[0][mode - 1]
    errors = []
    for per_period in (20, 40):
        h = 2 * math.pi / w / per_period
        model = HermiteModel.build(BEAM, 20, h)
        _, shapes = model.modes(4)
        state = model.initial_state()
        state.v = shapes[:, mode - 1].copy()
        q = []
        for _ in range(4 * per_period):
            model.step_angle(state, 0.0)
            q.append(float(shapes[:, mode - 1] @ model.mass.matvec(state.v)))
        # the phase after four periods: cos(4 * 2 pi (1 + e)) = q[-1]
        phase = math.atan2(-float(shapes[:, mode - 1] @ model.mass.matvec(state.v_rate)) / w,
                           q[-1])
        errors.append(phase / (4 * 2 * math.pi))
        assert errors[-1] == pytest.approx(phase_error_per_period(w, h), rel=1e-3, abs=1e-12)
    assert math.log2(errors[0] / errors[1]) > 3.9
    # at the default 1 ms the time error of modes 1-4 is far below the space error
    dt = 1e-3 / THESIS.beam.time_scale
    assert abs(phase_error_per_period(w, dt)) < 2e-5


def test_work_in_a_step_is_its_mean_torque_times_the_angle_when_the_rate_is_held():
    model = HermiteModel.build(BEAM, 12, PERIOD / 50, effects=Effects(extension=True))
    state = model.initial_state()
    model.step_angle(state, 0.01)
    for _ in range(20):
        before = state.theta
        torque = model.step_angle(state, state.theta + 0.01)
        assert state.work == pytest.approx(torque * model.time_step * (state.theta - before)
                                           / model.time_step, rel=1e-9, abs=1e-18)


def test_damping_only_takes_energy_out():
    model = HermiteModel.build(BEAM, 12, PERIOD / 50, effects=Effects(damping=0.04 / W1))
    state = model.initial_state()
    _, shapes = model.modes(2)
    state.v = 1e-3 * (shapes[:, 0] + shapes[:, 1])
    energies = [model.energy(state)]
    for _ in range(300):
        model.step_angle(state, 0.0)
        energies.append(model.energy(state))
    assert np.all(np.diff(energies) < 0)
    sigma, _ = oracles.kelvin_voigt_decay(0.04 / W1, W1)
    # mode 1's energy decays as exp(-2 sigma t); mode 2 is gone by the end
    t = 300 * model.time_step
    assert energies[-1] / energies[0] < math.exp(-2 * sigma * t) * 0.6


def _drive_mismatch(per_period):
    """Feed the velocity drive's mean torques to a free hub; give the angle and tip gaps."""
    profile = SmoothedPulse(math.pi / 2, 2 * PERIOD, 0.25 * PERIOD)
    dt = PERIOD / per_period
    driven_model = HermiteModel.build(BEAM, 12, dt)
    free_model = HermiteModel.build(BEAM, 12, dt)
    driven, free = driven_model.initial_state(), free_model.initial_state()
    thetas, thetas_free, tips, tips_free = [], [], [], []
    for j in range(1, int(2.5 * per_period)):
        torque = driven_model.step_angle(driven, profile.angle(j * dt))
        free_model.step_torque(free, torque)
        thetas.append(driven.theta)
        thetas_free.append(free.theta)
        tips.append(driven_model.tip_deflection(driven))
        tips_free.append(free_model.tip_deflection(free))
    return (np.abs(np.subtract(thetas, thetas_free)).max() / (math.pi / 2),
            np.abs(np.subtract(tips, tips_free)).max() / np.abs(tips).max())


def test_torque_drive_reproduces_the_velocity_drive_motion():
    """
    Check the torque drive against the velocity drive's torques.

    A held rate jumps at the step's start, a held torque spreads over it:
    the two drives differ by half a step's turning, so by O(dt).
    """
    coarse, fine = _drive_mismatch(200), _drive_mismatch(400)
    assert fine[0] < 2e-3 and fine[1] < 1e-2
    assert fine[0] < 0.6 * coarse[0] and fine[1] < 0.6 * coarse[1]


@pytest.mark.parametrize('per_period', [20, 5])
def test_light_hub_in_torque_mode_keeps_its_energy_at_large_steps(per_period):
    light = dataclasses.replace(BEAM, hub_inertia=BEAM.hub_inertia / 1000)
    dt = PERIOD / per_period
    model = HermiteModel.build(light, 20, dt)
    state = model.initial_state()
    push = max(per_period, 4)
    torque = 0.1 * W1 * light.rigid_inertia / (push * dt)
    shape = 1.0 - np.cos(2 * np.pi * (np.arange(push) + 0.5) / push)
    for j in range(push):
        model.step_torque(state, torque * shape[j])
    start = model.energy(state)
    energies = []
    for _ in range(100 * per_period):
        model.step_torque(state, 0.0)
        energies.append(model.energy(state))
    assert np.all(np.isfinite(energies))
    # the shape- and rate-dependent coefficients at the step's middle: no drift
    assert max(energies) < 1.005 * start
    assert min(energies) > 0.995 * start


def test_velocity_drive_is_stable_far_beyond_the_highest_frequency():
    """Two steps per first-mode period: the top mode of 40 elements gets w h ~ 1e4."""
    model = HermiteModel.build(BEAM, 40, PERIOD / 2)
    state = model.initial_state()
    model.step_angle(state, 0.05)
    rate = state.rate
    # at a held rate the rotating frame's energy E - rate H is what is kept
    jacobi, energies = [], []
    for _ in range(400):
        model.step_angle(state, state.theta + 0.05)
        energies.append(model.energy(state))
        jacobi.append(energies[-1] - rate * model.momentum(state.v, state.v_rate, rate))
    # kept to the rounding of stage solves whose w h reach 1e4
    assert np.ptp(jacobi) < 1e-6 * np.abs(energies).max()
    assert np.abs(state.v).max() < 1.0


def _pulse_error(te, n, h, pulse_end=None):
    modes = ModalBeam.build(BEAM, 30)
    rate = (math.pi / 2) / te
    steps = int(round(1.3 * te / h))
    model = HermiteModel.build(BEAM, n, h)
    tip = drive_profile(model, rectangular_pulse(rate * te / (pulse_end or te), pulse_end or te),
                        steps).tip
    ref = exact_pulse(modes, rate, te, np.arange(steps + 1) * h).tip_deflection
    return np.abs(tip - ref).max() / np.abs(ref).max()


def test_thesis_pulse_with_its_edge_between_steps_is_split_not_rounded():
    te = cancelling_final_time(W1, math.pi / 2, 6)
    h = te / 2000.5                                 # te falls half way through a step
    split = _pulse_error(te, 20, h)
    rounded = _pulse_error(te, 20, h, pulse_end=round(te / h) * h)
    assert split < 3e-3
    assert rounded > 2 * split


def test_thesis_pulse_converges_in_the_step_and_the_grid():
    te = cancelling_final_time(W1, math.pi / 2, 6) / 3
    errors = [_pulse_error(te, n, te / steps) for n, steps in ((6, 500), (12, 1000))]
    assert errors[1] < 0.3 * errors[0]


def test_held_stretches_by_transition_match_single_steps():
    effects = Effects(centrifugal_stiffening=True, extension=True, damping=0.01 / W1)
    model = HermiteModel.build(BEAM, 8, PERIOD / 100, effects=effects)
    profile = SmoothedPulse(math.pi / 2, 3 * PERIOD, 0.2 * PERIOD)
    steps = 400
    run = drive_profile(model, profile, steps)
    assert run.linear_steps > steps // 2, 'the held stretches were hardly taken by products'
    single = model.initial_state()
    tips, roots = [0.0], [0.0]
    means = []
    h, breaks = model.time_step, sorted(profile.breakpoints())
    for j in range(1, steps + 1):
        # the ramps' steps at their stage times, as drive_profile takes them
        pieces = pieces_of_step(profile, (j - 1) * h, j * h, breaks, smooth=True)
        means.append(model.step_rates(single, pieces)
                     if any(isinstance(p, SmoothPiece) for p in pieces)
                     else model.step_angle(single, profile.angle(j * h)))
        tips.append(model.tip_deflection(single))
        roots.append(model.root_moment(single))
    # the torque at a level: the mean of the steps on either side (drive_profile)
    torques = np.concatenate([means[:1], 0.5 * (np.array(means[:-1]) + means[1:])])
    scale = np.abs(tips).max()
    assert np.abs(run.tip - tips).max() < 1e-9 * scale
    assert np.abs(run.root - roots).max() < 1e-9 * np.abs(roots).max()
    assert np.abs(run.torque[:-1] - torques).max() < 1e-8 * np.abs(torques).max()
    assert np.isnan(run.torque[-1])
    assert run.state.theta == pytest.approx(single.theta, rel=1e-12)


def test_simulate_runs_hermite_and_its_smooth_maneuver_error_is_fourth_order_in_the_grid():
    profile = SmoothedPulse(math.pi / 2, 3 * PERIOD, 0.5 * PERIOD)
    reference = methods.exact_solution(BEAM, profile, 4 * PERIOD, time_step=PERIOD / 200,
                                       n_modes=12)
    errors = []
    for n in (3, 6):
        sol = methods.simulate(BEAM, profile, 4 * PERIOD, 'hermite', grid_points=n,
                               time_step=PERIOD / 200)
        errors.append(np.abs(sol.tip_deflection - reference.tip_deflection).max()
                      / np.abs(reference.tip_deflection).max())
    assert math.log2(errors[0] / errors[1]) > 3.5, errors


class _DenseStages:
    """
    A Hermite model's Gauss stage systems written out with dense matrices: the reference.

    With S the spin matrix (G = -S), at the hub rate r the stage matrix is
    M + a h (C + 2 r A) + (a h)^2 (K + r^2 S), the right-hand side
    h f(x, x') - a h^2 (K + r^2 S) x', f = -(K + r^2 S) x - (C + 2 r A) x' + r^2 c;
    the torque drive borders it with the hub row (module docstring of
    model/hermite.py), its coefficients at the pass's centre.
    """

    def __init__(self, model):
        n = model.n_bending
        zero = np.zeros((n, n))
        self.mass, self.stiffness, self.spin = (
            b.to_dense() for b in (model.mass, model.stiffness, model.spin))
        self.drag = model.damping.to_dense() if model.damping is not None else zero
        self.cross = model.cross.to_dense() if model.cross is not None else zero
        load = model.centrifugal_load
        self.load = load if load is not None else np.zeros(n)
        self.coupling, self.rigid = model.coupling, model.rigid_inertia

    def _system(self, x, w, r, h):
        ah = STAGE_ROOT * h
        stiffness = self.stiffness + r * r * self.spin
        drag = self.drag + 2.0 * r * self.cross
        rhs = h * (-stiffness @ x - drag @ w + r * r * self.load) - ah * h * (stiffness @ w)
        return self.mass + ah * drag + ah * ah * stiffness, rhs

    @staticmethod
    def _update(h, x, w, omega):
        return x + h * w + (2.0 * ALPHA * STAGE_ROOT * h * omega).real, \
            w + (2.0 * ALPHA * omega).real

    def jump(self, x, w, r, rate):
        """Give x' after the hub rate jumps from r to `rate`, the beam's momentum kept."""
        return w - (rate - r) * np.linalg.solve(self.mass, self.coupling + self.cross @ x)

    def held(self, x, w, r, h):
        stage, rhs = self._system(x, w, r, h)
        return self._update(h, x, w, np.linalg.solve(stage, rhs))

    def torque(self, x, w, theta, r, torque, h):
        n = len(x)
        x_c, r_c = x, r
        for _ in range(TORQUE_PASSES):
            stage, rhs = self._system(x, w, r_c, h)
            column = self.coupling + self.cross @ x_c
            gyro = self.load - self.spin @ x_c
            bordered = np.zeros((n + 1, n + 1), dtype=complex)
            bordered[:n, :n], bordered[:n, n] = stage, column
            bordered[n, :n] = column + 2.0 * STAGE_ROOT * h * r_c * gyro
            bordered[n, n] = self.rigid - x_c @ self.spin @ x_c + 2.0 * self.load @ x_c
            omega = np.linalg.solve(bordered,
                                    np.append(rhs, h * (torque - 2.0 * r_c * gyro @ w)))
            x_end, w_end = self._update(h, x, w, omega[:n])
            theta_end, r_end = self._update(h, theta, r, omega[n])
            x_c, r_c = 0.5 * (x + x_end), 0.5 * (r + r_end)
        return x_end, w_end, theta_end, r_end


def _fine_grid_cases():
    """(model, held rate, torque), nondimensional, at N = 200."""
    plant = Plant(THESIS, 200, 1e-3)
    scale = plant.beam
    every = Effects(rotary_inertia=True, centrifugal_stiffening=True, extension=True,
                    damping=1e-3, payload_mass=0.5, payload_inertia=1e-3)
    return [(plant.model, 0.3 * scale.time_scale, 0.005 / scale.torque_scale),
            (HermiteModel.build(BEAM, 200, 1e-2, effects=every), 0.5, 0.3)]


@pytest.mark.parametrize('case', [0, 1], ids=['thesis', 'every-effect'])
def test_fine_grid_steps_are_the_dense_stage_solves(case):
    """
    Check held-rate and torque steps at N = 200 against the stage systems solved dense.

    The thesis scene at its 1 ms step (0.3 rad/s, 0.005 N m) and a model
    with every effect at a fast spin.  The thesis stage matrix is
    ill-conditioned at this grid (condition number near 1e8), so two
    correct solves may differ by up to about 1e-8 of a solution: the
    tolerances are that rounding (docs/realtime.md gives the differences
    found).  The held steps cover a rate's first step (the jump and the
    step by products) and the two after it (the held operator built,
    then reused).
    """
    model, rate, torque = _fine_grid_cases()[case]
    dense = _DenseStages(model)
    h = model.time_step
    state = model.initial_state()
    for j in range(40):                     # a ramp, so that the beam is moving
        model.step_angle(state, state.theta + rate * h * min(1.0, j / 20))

    def close(a, b, tol):
        return np.abs(a - b).max() <= tol * np.abs(b).max()

    new_rate = 1.5 * rate
    for j in range(3):
        x, w, r = state.v, state.v_rate, state.rate
        expected = dense.held(x, dense.jump(x, w, r, new_rate), new_rate, h)
        model.step_angle(state, state.theta + new_rate * h)
        assert close(state.v, expected[0], 1e-8) and close(state.v_rate, expected[1], 1e-8), j
    for j in range(3):
        x, w, theta, r = state.v, state.v_rate, state.theta, state.rate
        expected = dense.torque(x, w, theta, r, torque, h)
        model.step_torque(state, torque)
        assert close(state.v, expected[0], 1e-8) and close(state.v_rate, expected[1], 1e-8), j
        assert state.theta == pytest.approx(expected[2], rel=1e-9), j
        assert state.rate == pytest.approx(expected[3], rel=2e-8), j


def test_a_held_step_reuses_the_start_momentum_only_of_the_state_it_computed():
    """The torque is the momentum change over the step, also after the state is set anew."""
    model = HermiteModel.build(BEAM, 8, PERIOD / 50)
    h = model.time_step
    state = model.initial_state()
    for _ in range(5):
        model.step_angle(state, state.theta + 0.1 * h)

    def torque_of_next_step(state):
        start = model.momentum(state.v, state.v_rate, state.rate)
        torque = model.step_angle(state, state.theta + 0.1 * h)
        return torque, (model.momentum(state.v, state.v_rate, state.rate) - start) / h

    torque, expected = torque_of_next_step(state)
    assert torque == expected
    model.set_flat_state(state, 2.0 * model.flat_state(state))
    torque, expected = torque_of_next_step(state)
    assert torque == expected
    state.rate *= 1.0 + 1e-6    # the same arrays at another rate: a jump back to 0.1
    torque, expected = torque_of_next_step(state)
    assert torque == expected
    copy = state.copy()
    torque, expected = torque_of_next_step(copy)
    assert torque == expected
