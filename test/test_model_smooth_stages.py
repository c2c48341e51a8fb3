"""Prescribed smooth hub motion is taken at the Gauss stage times (issue 25 item 2)."""
import math

from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.methods import simulate
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.trajectory import AngleProfile
import numpy as np
import pytest

SCENE = 'scenes/thesis.yaml'
MOVE, TURN = 0.6517, 0.5        # s, rad: a rest-to-rest turn, its end off every step grid
SAMPLE = 0.004                  # s: the tip compared at the multiples of the coarsest step


def _rest_to_rest(duration, angle):
    """Give the degree-9 polynomial whose rate's first three derivatives vanish at both ends."""
    c = (0, 0, 0, 0, 0, 126, -420, 540, -315, 70)
    return AngleProfile(0.0, (0.0, duration),
                        (tuple(angle * a / duration ** k for k, a in enumerate(c)),), 0.0,
                        'quintic')


def _tips(dt, method, end=0.7, n=20):
    engine = Engine(Plant(load_scene(SCENE), n, dt, method), Limits(10.0, 10.0))
    engine.drive.command_trajectory(_rest_to_rest(MOVE, TURN))
    every, tips = round(SAMPLE / dt), []
    for j in range(round(end / dt)):
        engine.step()
        if (j + 1) % every == 0:
            tips.append(engine.plant.tip_deflection)
    return np.array(tips)


@pytest.mark.parametrize('method', ['hermite', 'hermite-exact'])
def test_a_smooth_trajectory_converges_at_fourth_order_against_the_same_grid(method):
    reference = _tips(SAMPLE / 64, method)
    peak = np.max(np.abs(reference))
    errors = [np.max(np.abs(_tips(dt, method) - reference)) / peak
              for dt in (SAMPLE / 2, SAMPLE / 4, SAMPLE / 8)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders >= 3.8), (errors, orders)


def test_a_fine_grid_takes_a_smooth_stretch_without_rounding_loss():
    # the grid is converged by N = 250; in double N = 1000 would differ by 4e-8 of the peak
    coarse, fine = (_tips(1e-3, 'hermite', end=0.35, n=n) for n in (250, 1000))
    assert np.max(np.abs(fine - coarse)) <= 1e-10 * np.max(np.abs(coarse))


def test_a_piece_at_a_held_rate_is_the_held_step():
    plant = Plant(load_scene(SCENE), 20, 1e-3, 'hermite')
    for _ in range(5):
        plant.step_velocity(0.3)
    model, other = plant.model, plant.state.copy()
    rate, h = 0.3 * plant.beam.time_scale, model.time_step
    held = model.step_rates(plant.state, [(h, rate)])
    smooth = model.step_rates(other, [SmoothPiece(h, rate * h, ((rate, 0.0),) * 4)])
    assert np.max(np.abs(other.v - plant.state.v)) <= 1e-12 * np.max(np.abs(plant.state.v))
    assert smooth == pytest.approx(held, rel=1e-10)
    assert other.work == pytest.approx(plant.state.work, rel=1e-10)


def test_a_straight_piece_stays_held_and_a_curved_one_is_sampled_at_the_stage_times():
    profile = AngleProfile(0.0, (0.0, 0.5, 1.0), ((0.0, 0.2), (0.1, 0.2, 0.3)), 0.0, 'quintic')
    assert profile.pieces(0.1, 0.101, smooth=True) == [(pytest.approx(0.001), 0.2)]
    first, second = profile.pieces(0.4995, 0.5005, smooth=True)
    assert first == (pytest.approx(0.0005), 0.2)
    assert isinstance(second, SmoothPiece) and second.duration == pytest.approx(0.0005)
    t = 0.5 + 0.0005 * (0.5 + math.sqrt(3) / 6)
    assert second.motion[2] == pytest.approx((0.2 + 0.6 * (t - 0.5), 0.6))


def test_a_smoothed_pulse_run_converges_faster_than_second_order():
    # its rate ramps' accelerations jump at the breakpoints, which excites the grid's
    # higher modes beyond these steps: the order lies between 2 and 4 (docs/numerics.md)
    beam = load_beam(default_beam_file())
    nd, scale = beam.nondimensional(), beam.time_scale
    pulse = SmoothedPulse(math.pi / 2, 1.0 / scale, 0.05 / scale)

    def tips(dt):
        run = simulate(nd, pulse, 1.5 / scale, 'hermite', grid_points=20, time_step=dt / scale)
        return run.tip_deflection[::round(SAMPLE / dt)]
    reference = tips(SAMPLE / 64)
    coarse, fine = (np.max(np.abs(tips(dt) - reference)) for dt in (SAMPLE / 2, SAMPLE / 4))
    assert math.log2(coarse / fine) >= 2.5
