"""
Hard cases that must stay numerically honest.

Each asserts boundedness, the energy balance, or the exact growth rate,
never just 'it ran'.
"""
import dataclasses
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.paths import default_beam_file
import numpy as np
import pytest

BEAM_SI = load_beam(default_beam_file())
BEAM = BEAM_SI.nondimensional()
W1 = ModalBeam.build(BEAM, 1).frequency[0]
ANGLE = math.pi / 2


def _excited_state(model, seed=1):
    """Return a state with every discrete mode excited, the hub at rest."""
    state = model.initial_state()
    rng = np.random.default_rng(seed)
    _, shapes = methods.fd_modes(model, model.grid.size)
    q = rng.normal(size=shapes.shape[1]) * 1e-3
    state.v = shapes @ q
    state.v_prev = shapes @ (q * (1 + 1e-3 * rng.normal(size=q.size)))
    return state


def _held_hub_energies(model, levels):
    """
    Give model.energy of every state of a held-hub run, all in one go.

    levels[j] and levels[j + 1] are the two beam levels of state j.  With the
    hub held its rate is zero, so model.energy reduces to the beam's kinetic
    and strain energy; the run cross-checks this against model.energy itself.
    """
    mass, stiffness = model.mass.sparse(), model.stiffness.sparse()
    before, after = levels[:-1], levels[1:]
    rate = (after - before) / model.time_step
    mid = 0.5 * (after + before)
    change = after - before

    def form(matrix, x):
        return np.einsum('ij,ij->i', x, (matrix @ x.T).T)
    return 0.5 * form(mass, rate) + 0.5 * form(stiffness, mid) \
        + 0.5 * (model.beta - 0.25) * form(stiffness, change)


def _free_run(model, state, steps, check_every=1000):
    """Step with the hub held still; the energy after each step."""
    theta = state.theta
    assert state.theta_prev == theta
    levels = np.empty((steps + 1, state.v.size))
    levels[0] = state.v
    checked = []
    for j in range(steps):
        model.step_angle(state, theta)
        levels[j + 1] = state.v
        if j % check_every == 0 or j == steps - 1:
            checked.append((j, model.energy(state)))
    assert state.theta == state.theta_prev == theta
    energies = _held_hub_energies(model, levels)
    rows, expected = zip(*checked)
    # the evaluation in bulk is the model's own energy, to round-off
    assert np.abs(energies[list(rows)] - expected).max() <= 1e-12 * np.abs(expected).max()
    return energies


@pytest.mark.parametrize('method', ['fd-staggered', 'thesis'])
def test_step_far_above_the_highest_grid_mode_period_conserves_energy(method):
    model0 = methods.compile_model(BEAM, 40, 1.0, method)
    highest = methods.fd_modes(model0, model0.grid.size)[0].max()
    dt = 100 * 2 * math.pi / highest          # 100 periods of the highest mode per step
    model = methods.compile_model(BEAM, 40, dt, method)
    state = _excited_state(model)
    energies = _free_run(model, state, 2000)
    assert np.all(np.isfinite(energies))
    # exact in exact arithmetic; what is left is round-off of the step
    # matrix, whose stiffness part dominates its mass part by 1e8 here
    assert np.abs(energies / energies[0] - 1).max() < 1e-5


@pytest.mark.parametrize('n', [400, pytest.param(800, marks=pytest.mark.slow)])
def test_fine_grids_stay_accurate_despite_conditioning(n):
    model = methods.compile_model(BEAM, n, 10.0, 'fd-staggered')
    frequency = methods.fd_modes(model, 1)[0][0]
    # the O(dx^2) error of the published matrix is 0.53 / N^2 (3e-6 at
    # N = 400); the dense eigensolver's round-off on a matrix of condition
    # ~N^4 is of the same size, so only its scale is checked here
    assert abs(frequency / W1 - 1) < 1e-5
    te = cancelling_final_time(W1, ANGLE, 1)
    sol = methods.simulate(BEAM, rectangular_pulse(ANGLE / te, te), 0.3 * te, 'fd-staggered',
                           grid_points=n, time_step=te / 2000)
    exact = methods.exact_solution(BEAM, rectangular_pulse(ANGLE / te, te), 0.3 * te,
                                   time_step=te / 2000, n_modes=60)
    assert methods.relative_error(sol.tip_deflection, exact.tip_deflection)[1] < 2e-3


def _spin_growth(ratio, n=40, periods=6):
    """
    Spin the hub at ratio * w1 from a small first-mode deflection.

    Fit the growth of the first mode's amplitude.
    """
    dt = 2 * math.pi / W1 / 200
    model = methods.compile_model(BEAM, n, dt, 'fd-staggered')
    frequency, shapes = methods.fd_modes(model, 1)
    state = model.initial_state()
    rate = ratio * W1
    state.theta_prev = -rate * dt
    state.v = 1e-6 * shapes[:, 0]
    state.v_prev = state.v.copy()
    amplitude = []
    for j in range(200 * periods):
        model.step_angle(state, state.theta + rate * dt)
        amplitude.append(abs(float(shapes[:, 0] @ model.mass.matvec(state.v))))
    return np.array(amplitude), dt, frequency[0]


def test_spin_above_the_first_frequency_grows_at_the_exact_modal_rate():
    ratio = 1.05
    amplitude, dt, _ = _spin_growth(ratio)
    t = np.arange(1, amplitude.size + 1) * dt
    late = t > 0.5 * t[-1]
    growth = np.polyfit(t[late], np.log(amplitude[late]), 1)[0]
    exact = W1 * math.sqrt(ratio ** 2 - 1)
    assert growth == pytest.approx(exact, rel=0.01)


def test_spin_just_below_the_first_frequency_stays_bounded():
    amplitude, _, _ = _spin_growth(0.95, periods=20)
    # q'' + (w^2 - rate^2) q = 0 from rest at q0 = 1e-6: a slow oscillation of
    # amplitude q0 (period 3.2 first-mode periods), neither growing nor decaying
    assert amplitude.max() < 1.01e-6
    assert amplitude[-400:].max() > 0.99e-6 and amplitude.min() < 1e-8


def test_simulator_reports_the_unstable_spin_instead_of_hiding_it():
    plant = Plant(BEAM_SI, 20, 2e-3)
    rate = 1.2 * W1 / BEAM_SI.time_scale          # 20 % above the first natural frequency
    for _ in range(int(20.0 / plant.time_step)):
        plant.step_velocity(rate)
        if plant.validity() is not None:
            break
    assert plant.validity() is not None and '10%' in plant.validity()
    assert np.all(np.isfinite(plant.state.v))


@pytest.mark.slow
def test_a_million_steps_of_free_vibration_keep_the_energy():
    # The error is a round-off drift, linear in the steps (docs/numerics.md): 5e4 steps
    # measure its rate as well as 1e6 do, and a million steps are held to 1e-9 by it.
    model = methods.compile_model(BEAM, 6, 2 * math.pi / W1 / 50, 'fd-staggered')
    state = _excited_state(model, seed=3)
    e0 = model.energy(state)
    error = _free_run(model, state, 50_000) / e0 - 1
    assert state.step == 50_000
    steps = np.arange(error.size)
    drift, offset = np.polyfit(steps, error, 1)      # per step
    wobble = float(np.abs(error - (offset + drift * steps)).max())
    assert abs(offset) + abs(drift) * 1_000_000 + wobble < 1e-9
    assert float(np.abs(error).max()) < 1e-9 * error.size / 1_000_000


def test_impulsive_start_at_100_times_the_thesis_rate_is_reported_not_hidden():
    te = cancelling_final_time(W1, ANGLE, 6)
    rate = 100 * ANGLE / te / BEAM_SI.time_scale     # 31.5 rad/s, four times w1
    plant = Plant(BEAM_SI, 20, 1e-3)
    plant.step_velocity(rate)
    first = plant.tip_deflection
    # the jump starts the beam at -(r0 + L) * rate relative to the hub
    assert first == pytest.approx(-(BEAM_SI.hub_radius + BEAM_SI.length) * rate * 1e-3, rel=0.05)
    for _ in range(2000):
        plant.step_velocity(rate)
        if plant.validity() is not None:
            break
    assert plant.validity() is not None
    assert np.all(np.isfinite(plant.state.v))


@pytest.mark.parametrize('factor,angle', [(1e4, ANGLE), (1e-2, 1.5 * ANGLE)])
def test_stiff_and_very_soft_beams_match_the_exact_solution(factor, angle):
    beam = dataclasses.replace(BEAM, slenderness=BEAM.slenderness * factor)
    modes = ModalBeam.build(beam, 60)
    te = cancelling_final_time(modes.frequency[0], angle, 6)
    profile = rectangular_pulse(angle / te, te)
    sol = methods.simulate(beam, profile, 1.1 * te, 'fd-staggered', grid_points=40,
                           time_step=te / 10000)
    exact = methods.exact_solution(beam, profile, 1.1 * te, time_step=te / 10000, n_modes=60)
    peak = np.abs(exact.tip_deflection).max()
    assert peak < 0.1                  # inside the model's validity, the soft one near its edge
    assert methods.relative_error(sol.tip_deflection, exact.tip_deflection)[1] < 0.02
