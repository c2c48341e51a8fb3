"""The finite-difference scheme against the exact modal solution."""
import dataclasses
import functools
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np
import pytest

BEAM = load_beam(default_beam_file()).nondimensional()
ANGLE = math.pi / 2
MODES = ModalBeam.build(BEAM, 60)
TE = cancelling_final_time(MODES.frequency[0], ANGLE, 6)
TE_NON_CANCELLING = math.sqrt(4 * 6.5 ** 2 * math.pi ** 2 + ANGLE ** 2) / MODES.frequency[0]


def observed_order(errors, ratio=2.0):
    return [math.log(a / b) / math.log(ratio) for a, b in zip(errors, errors[1:])]


@pytest.mark.parametrize('method', ['fd-staggered', 'fd-ghost', 'thesis'])
def test_natural_frequencies_converge_at_second_order(method):
    errors = []
    for n in (10, 20, 40, 80):
        model = methods.compile_model(BEAM, n, 1.0, method)
        frequency, _ = methods.fd_modes(model, 2)
        errors.append(np.abs(frequency / MODES.frequency[:2] - 1).max())
    orders = observed_order(errors)
    assert min(orders) > 1.9 and max(orders) < 2.1, orders


@functools.lru_cache(maxsize=None)
def _exact_tip(profile, end_time, steps, n_modes):
    return methods.exact_solution(BEAM, profile, end_time, time_step=end_time / steps,
                                  n_modes=n_modes).tip_deflection


def _tip_error(method, profile, end_time, n, steps, n_modes=60):
    fd = methods.simulate(BEAM, profile, end_time, method, grid_points=n,
                          time_step=end_time / steps)
    exact = _exact_tip(profile, end_time, steps, n_modes)
    return methods.relative_error(fd.tip_deflection, exact)[1]


@pytest.mark.parametrize('method', ['fd-staggered', 'fd-ghost'])
def test_thesis_pulse_tip_deflection_converges(method):
    """
    Check that the RMS tip error on the thesis pulse converges with the grid.

    The velocity jumps excite every mode; the phase error of the high
    modes limits the observed order of the RMS tip error below 2 (measured
    1.3-1.7, see README).
    """
    profile = rectangular_pulse(ANGLE / TE, TE)
    errors = [_tip_error(method, profile, 1.2 * TE, n, 300 * n) for n in (10, 20, 40)]
    orders = observed_order(errors)
    assert min(orders) > 1.2, (errors, orders)
    assert errors[-1] < 0.025


@pytest.mark.parametrize('method', ['fd-staggered', 'fd-ghost'])
def test_smooth_maneuver_converges_at_second_order(method):
    ramp = 0.25 * TE / 6                      # a quarter of a first-mode period
    profile = SmoothedPulse(ANGLE, TE, ramp)
    # the smooth ramps leave the high modes at rest: 6 exact modes suffice
    errors = [_tip_error(method, profile, 1.2 * TE, n, 60 * n, n_modes=6) for n in (10, 20, 40)]
    orders = observed_order(errors)
    assert min(orders) > 1.8, (errors, orders)


def test_published_closure_is_more_accurate_than_ours():
    """Measured, which is why the default 'fd-staggered' keeps the published matrix."""
    profile = rectangular_pulse(ANGLE / TE, TE)
    published = _tip_error('fd-staggered', profile, 1.2 * TE, 20, 5000)
    ghost = _tip_error('fd-ghost', profile, 1.2 * TE, 20, 5000)
    assert published < 0.6 * ghost


def _first_mode_residual(method, final_time, n=20, steps=5000):
    profile = rectangular_pulse(ANGLE / final_time, final_time)
    sol = methods.simulate(BEAM, profile, 1.1 * final_time, method, grid_points=n,
                           time_step=final_time / steps)
    return sol.residual[0]


@pytest.mark.parametrize('method', ['fd-staggered', 'thesis'])
def test_fd_leaves_no_first_mode_residual_with_its_own_final_time(method):
    te_fd = methods.fd_cancelling_final_time(
        lambda dt: methods.compile_model(BEAM, 20, dt, method), ANGLE, 6)
    non_cancelling = _first_mode_residual(method, TE_NON_CANCELLING)
    own = _first_mode_residual(method, te_fd)
    exact_te = _first_mode_residual(method, TE)
    assert own < 0.01 * non_cancelling
    # with the exact te the grid's first frequency, 0.13 % high at N = 20,
    # puts kappa te about 0.05 rad past 12 pi: a few per cent is left
    assert 0.01 * non_cancelling < exact_te < 0.05 * non_cancelling


def test_rigid_limit_torque_is_rigid_inertia_times_acceleration():
    """
    Check that the torque tends to the rigid inertia times the acceleration.

    As the beam stiffens the torque tends to It theta'' with the exact
    It = Ih + int (r0+x)^2; what is left is the beam's own ringing.
    """
    te = 2000.0
    profile = SmoothedPulse(ANGLE, te, 0.5 * te)
    errors = []
    for factor in (1e4, 1e6, 1e8):
        stiff = dataclasses.replace(BEAM, slenderness=BEAM.slenderness * factor)
        sol = methods.simulate(stiff, profile, te, 'fd-staggered', grid_points=40,
                               time_step=te / 4000)
        expected = BEAM.rigid_inertia * np.asarray(profile.acceleration(sol.t))
        errors.append(np.abs(sol.hub_torque[1:-1] - expected[1:-1]).max() / np.abs(expected).max())
    assert errors[0] > 5 * errors[1] > 25 * errors[2]
    assert errors[2] < 5e-4


def _work_and_energy(method, profile, end_time, n, steps):
    dt = end_time / steps
    model = methods.compile_model(BEAM, n, dt, method)
    state = model.initial_state()
    angles = profile.angle(np.arange(1, steps + 1) * dt)
    work, theta_prev, energies = 0.0, 0.0, [model.energy(state)]
    for j in range(steps):
        theta_before = state.theta
        torque = model.step_angle(state, angles[j])
        # torque at level j times the angle increment centred on it
        work += torque * 0.5 * (state.theta - theta_prev)
        theta_prev = theta_before
        energies.append(model.energy(state))
    return work, energies


@pytest.mark.parametrize('method', ['fd-staggered', 'fd-ghost'])
def test_power_balance_hub_work_equals_energy_change(method):
    ramp = 0.5 * TE / 6
    profile = SmoothedPulse(ANGLE, TE / 6, ramp)
    mismatch = []
    for steps in (1000, 2000):
        work, energies = _work_and_energy(method, profile, TE / 6 * 1.2, 20, steps)
        change = energies[-1] - energies[0]
        mismatch.append(abs(work - change) / max(map(abs, energies)))
    assert mismatch[1] < 1e-3
    assert mismatch[1] < 0.5 * mismatch[0]      # and it shrinks with the step


@pytest.mark.parametrize('steps_per_period', [20, 5])
def test_light_hub_in_torque_mode_stays_bounded_at_a_large_step(steps_per_period):
    """
    Check that a torque step on a very light hub stays bounded.

    Ih at 1/1000 of the thesis's: the beam dominates the hub's inertia.
    A torque held for one first-mode period spins the arm up to a tenth of
    the first natural frequency, keeping the deflection inside the model's
    10 % validity (the spin terms are lagged, so far beyond it the energy
    is not conserved).
    """
    light = dataclasses.replace(BEAM, hub_inertia=BEAM.hub_inertia / 1000)
    period = 2 * math.pi / MODES.frequency[0]
    dt = period / steps_per_period
    model = methods.compile_model(light, 40, dt, 'fd-staggered')
    state = model.initial_state()
    push = steps_per_period
    torque = 0.1 * MODES.frequency[0] * light.rigid_inertia / (push * dt)
    # a raised-cosine push: a torque step would ring the stiff hub-on-root mode
    shape = 1.0 - np.cos(2 * np.pi * (np.arange(push) + 0.5) / push)
    energies = []
    for j in range(200 * steps_per_period):
        model.step_torque(state, torque * shape[j] if j < push else 0.0)
        energies.append(model.energy(state))
    energies = np.array(energies[push + 1:])
    assert np.all(np.isfinite(energies))
    # bounded: the energy never grows; at 5 steps a period the lagged spin
    # terms bleed some off (measured 54 %), at 20 steps a period little
    assert energies.max() < 1.02 * energies[0]
    if steps_per_period >= 20:
        assert energies.min() > 0.9 * energies[0]
    assert abs(model.tip_deflection(state)) < 0.1


def test_torque_mode_reproduces_the_velocity_mode_motion():
    profile = SmoothedPulse(ANGLE, TE / 3, TE / 24)
    dt = TE / 3 / 2000
    velocity_model = methods.compile_model(BEAM, 20, dt, 'fd-staggered')
    torque_model = methods.compile_model(BEAM, 20, dt, 'fd-staggered')
    driven, free = velocity_model.initial_state(), torque_model.initial_state()
    angles = profile.angle(np.arange(1, 2401) * dt)
    tips, tips_free, thetas, thetas_free = [], [], [], []
    for j in range(2400):
        torque = velocity_model.step_angle(driven, angles[j])
        torque_model.step_torque(free, torque)
        tips.append(velocity_model.tip_deflection(driven))
        tips_free.append(torque_model.tip_deflection(free))
        thetas.append(driven.theta)
        thetas_free.append(free.theta)
    assert np.abs(np.subtract(thetas, thetas_free)).max() < 1e-3 * ANGLE
    assert np.abs(np.subtract(tips, tips_free)).max() < 1e-2 * np.abs(tips).max()
