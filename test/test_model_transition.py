"""
Several steps at once (model/transition.py) against the model stepped one by one.

The transition matrix is probed from the model's own step, so the two must
agree to round-off: TOLERANCE below, relative to the largest |value| of
the compared state.  A wrong matrix (a missing term, a stale factor) is
off by far more, as the last test shows.
"""
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import HeldRate
from flexbeam_sim.model.transition import MAX_PRODUCT_SIZE
from flexbeam_sim.model.transition import path_pays_off
from flexbeam_sim.model.transition import plan_pays_off
from flexbeam_sim.model.transition import product_size
from flexbeam_sim.model.transition import takes_products
from flexbeam_sim.model.transition import Transition
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
import numpy as np
import pytest

TOLERANCE = 1e-9     # round-off of a few hundred steps, relative to the state's peak
DT = 1e-3
SCENES = ('thesis', 'fast_spin', 'coupled', 'damped', 'payload', 'rayleigh')


def spun_up(scene: str, method: str = 'fd-staggered', grid_points: int = 12, rate: float = 2.0):
    """Return a plant that accelerated, then held `rate` for one step (the step is linear)."""
    plant = Plant(load_scene(f'scenes/{scene}.yaml'), grid_points, DT, method)
    for j in range(40):                     # a ramp leaves the beam ringing
        plant.step_velocity(rate * (j + 1) / 40)
    plant.step_velocity(rate)
    return plant


def one_by_one(plant: Plant, rate: float, k: int):
    tips = []
    for _ in range(k):
        plant.step_velocity(rate)
        tips.append(plant.model.tip_deflection(plant.state))
    return np.array(tips)


def several(plant: Plant, rate: float, k: int):
    model = plant.model
    rate_model = rate * plant.beam.time_scale
    held = HeldRate(model, plant.state, rate_model)
    theta_prev, theta = plant.state.theta_prev, plant.state.theta
    for _ in range(k):                      # the node's arithmetic for the hub angle
        theta_prev, theta = theta, theta + rate * plant.time_step
    rows, offsets = held.transition.readout(held.tip_row, k)
    tips = rows @ model.flat_state(plant.state) + offsets
    assert held.advance(plant.state, k, (theta_prev, theta), math.inf)
    return tips


def assert_same(a, b, what):
    scale = max(np.max(np.abs(a)), np.max(np.abs(b)))
    assert scale > 0.0, f'{what}: nothing moved, the comparison would prove nothing'
    err = np.max(np.abs(a - b)) / scale
    assert err < TOLERANCE, f'{what}: several-step differs by {err:.2e} of the peak'


@pytest.mark.parametrize('scene', SCENES)
def test_held_velocity_matches_single_steps_in_every_scene(scene):
    rate, k = 2.0, 300
    reference, fast = spun_up(scene), spun_up(scene)
    tips_ref = one_by_one(reference, rate, k)
    tips = several(fast, rate, k)
    assert_same(tips, tips_ref, f'{scene}: tip after every step')
    assert_same(fast.state.v, reference.state.v, f'{scene}: beam unknowns')
    assert_same(fast.state.v_prev, reference.state.v_prev, f'{scene}: previous level')
    assert fast.state.theta == reference.state.theta
    assert fast.state.theta_prev == reference.state.theta_prev
    assert fast.state.step == reference.state.step


@pytest.mark.parametrize('method', sorted(METHODS))
def test_every_scheme_and_a_fine_grid(method):
    grid_points = 40
    reference = spun_up('thesis', method, grid_points)
    fast = spun_up('thesis', method, grid_points)
    one_by_one(reference, 2.0, 50)
    several(fast, 2.0, 50)
    assert_same(fast.state.v, reference.state.v, method)


def test_the_step_after_a_several_step_advance_is_the_plain_step():
    """The torque comes from the one real step that ends an interval: same as single steps."""
    reference, fast = spun_up('fast_spin'), spun_up('fast_spin')
    one_by_one(reference, 2.0, 9)
    several(fast, 2.0, 9)
    reference.step_velocity(2.0)
    fast.step_velocity(2.0)
    assert abs(fast.hub_torque - reference.hub_torque) < TOLERANCE * abs(reference.hub_torque)
    assert abs(reference.hub_torque) > 0.0


def test_an_advance_past_the_limit_leaves_the_state_untouched():
    plant = spun_up('thesis')
    held = HeldRate(plant.model, plant.state, 2.0 * plant.beam.time_scale)
    before = plant.model.flat_state(plant.state).copy()
    step, theta = plant.state.step, plant.state.theta
    rows, offsets = held.transition.readout(held.tip_row, 300)
    peak = float(np.max(np.abs(rows @ before + offsets)))
    assert peak > 0.0
    assert not held.advance(plant.state, 300, (0.0, 1.0), 0.5 * peak)
    assert np.array_equal(plant.model.flat_state(plant.state), before)
    assert (plant.state.step, plant.state.theta) == (step, theta)
    assert held.advance(plant.state, 300, (0.0, 1.0), 2.0 * peak)


def test_powers_and_readout_agree_with_repeated_products():
    rng = np.random.default_rng(1)
    a = 0.3 * rng.standard_normal((6, 6))
    g = rng.standard_normal(6)

    def step(y, s):
        return a @ y + g * s[0] + 0.5

    transition = Transition.probe(step, 6, n_inputs=1)
    y = rng.standard_normal(6)
    expected, outputs = y.copy(), []
    row = rng.standard_normal(6)
    for _ in range(7):
        expected = step(expected, [2.0])
        outputs.append(row @ expected)
    np.testing.assert_allclose(transition.advance(y, 7, (2.0, 1.0)), expected, rtol=1e-13)
    rows, offsets = transition.readout(row, 7, (2.0, 1.0))
    np.testing.assert_allclose(rows @ y + offsets, outputs, rtol=1e-12)


def test_a_transition_built_at_another_rate_is_detectably_wrong():
    """The comparison above can fail: the spin terms at 2 rad/s are not those at 2.2."""
    reference, fast = spun_up('thesis'), spun_up('thesis')
    one_by_one(reference, 2.0, 300)
    wrong = HeldRate(fast.model, fast.state, 2.2 * fast.beam.time_scale)
    assert wrong.advance(fast.state, 300, (0.0, 0.0), math.inf)
    err = np.max(np.abs(fast.state.v - reference.state.v)) / np.max(np.abs(reference.state.v))
    assert err > 1e3 * TOLERANCE


@pytest.mark.parametrize('grid_points, products', [(20, True), (200, False)])
def test_simulate_and_the_engine_follow_one_size_rule(grid_points, products):
    """Issue 22.1: simulate at N = 200 built 400 x 400 products the engine refuses."""
    plant = Plant(load_scene('scenes/thesis.yaml'), grid_points, DT, 'hermite')
    assert takes_products(plant.model) is products
    assert (product_size(plant.model) <= MAX_PRODUCT_SIZE) is products
    assert Engine(plant, Limits(10.0, 10.0)).takes_products is products
    beam = plant.beam.nondimensional()
    h = 0.002
    solution = methods.simulate(beam, rectangular_pulse(0.5, 200 * h), 400 * h, 'hermite',
                                grid_points=grid_points, time_step=h)
    assert (solution.linear_steps > 200) is products
    assert np.all(np.isfinite(solution.tip_deflection)) and np.any(solution.tip_deflection)


def test_the_product_rule_counts_operations_on_the_size_and_the_span_alone():
    """Issue 22.1: which arithmetic runs is a function of (size, span), the same on any machine."""
    assert plan_pays_off(80, 10, True)          # Hermite N = 20, a 100 Hz interval
    assert plan_pays_off(38, 2, False)          # fd N = 20, the shortest span
    # (320 + 2 + 640) x 320 multiply-adds and a call: more than half of two steps
    assert not plan_pays_off(MAX_PRODUCT_SIZE, 2, True)
    assert plan_pays_off(MAX_PRODUCT_SIZE, 10, True)
    assert not plan_pays_off(MAX_PRODUCT_SIZE + 2, 1000, False)    # too big to build
    assert not plan_pays_off(0, 1000, False)    # a rigid arm: nothing to multiply
    assert not plan_pays_off(80, 1, True)       # one step is a plain step
    assert path_pays_off(80, 64) and not path_pays_off(80, 63)
    assert path_pays_off(160, 1000)             # Hermite N = 40: two products a step pay
    assert not path_pays_off(MAX_PRODUCT_SIZE, 1000)    # N = 80: they cost about a step
    assert not path_pays_off(800, 10 ** 6)      # Hermite N = 200


@pytest.mark.parametrize('scene', ['thesis', 'coupled'])
def test_the_root_row_reads_the_root_moment_the_model_gives(scene):
    plant = spun_up(scene, 'hermite')
    model, state = plant.model, plant.state
    assert model.root_row is not None
    y = model.flat_state(state)
    got = float(model.root_row() @ y)
    assert got == pytest.approx(model.root_moment(state), rel=1e-12, abs=0.0)
    assert abs(got) > 0.0


def test_a_ramps_steps_sampled_at_once_are_the_pieces_of_each_step():
    # plan_steps samples the steps inside one smooth stretch together; each must be
    # what pieces_of_step gives that step alone (the steps across a breakpoint are it)
    from flexbeam_sim.model.maneuvers import SmoothedPulse
    from flexbeam_sim.model.transition import pieces_of_step
    from flexbeam_sim.model.transition import plan_steps
    profile = SmoothedPulse(1.2, 3.0, 0.37)
    h, steps = 0.05, 70
    rates, split = plan_steps(profile, h, steps)
    breaks = sorted(set(profile.breakpoints()))
    inside = [np.linspace(j * h, (j + 1) * h, 9) for j in range(steps)]
    curved = [j for j in range(steps) if not all(profile.steady(t) for t in inside[j])]
    assert sorted(split) == curved
    for j in curved:
        alone = pieces_of_step(profile, j * h, (j + 1) * h, breaks, smooth=True)
        assert len(split[j]) == len(alone)
        for a, b in zip(split[j], alone):
            np.testing.assert_allclose(np.asarray(a[:2]), np.asarray(b[:2]), rtol=1e-15)
            if len(a) == 3:
                np.testing.assert_allclose(np.asarray(a.motion), np.asarray(b.motion),
                                           rtol=1e-15, atol=1e-15)
    assert np.isnan(rates[curved]).all() and not np.isnan(np.delete(rates, curved)).any()
