"""
The accuracy target: in every scene its pick meets it against an oracle.

The oracles do not come from the code under test: the published rotating
cantilever (flapwise 11.2023 at mu = 10, 51.0805 at mu = 50; in-plane
sqrt(flap^2 - mu^2)), the tip-body cantilever's frequency equation and the
exact cantilever modes (test/oracles.py).
"""
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy
from flexbeam_sim.planning import model_form
from flexbeam_sim.sim.spin_hold import spin_unit
from flexbeam_sim.sim.spin_hold import spin_up_and_hold
from flexbeam_sim.sim.spin_hold import stiffened_scene
import oracles
import pytest

FLAPWISE = {10.0: oracles.ROTATING_CANTILEVER_TABLE[10], 50.0: 51.0805}


def _pick_model(choice, scene):
    return methods.compile_scene(scene, choice.grid_points,
                                 choice.time_step / scene.beam.time_scale, choice.method)


@pytest.mark.parametrize('mu', [10.0, 50.0])
def test_the_pick_holds_the_in_plane_frequency_at_high_spin(mu):
    scene = stiffened_scene(hub_radius=0.0)
    unit = spin_unit(scene.beam)
    choice = accuracy.choose(0.01, scene, mu / unit)
    reference = math.sqrt(FLAPWISE[mu] ** 2 - mu ** 2)
    model = _pick_model(choice, scene)
    rate = mu / unit * scene.beam.time_scale
    own = model.step_frequency(1, rate) / scene.beam.time_scale * unit
    assert abs(own / reference - 1.0) <= 0.01
    # the estimate tracks the true error of the first mode at the top of the range
    assert choice.worst_rate == pytest.approx(mu / unit)
    assert abs(own / reference - 1.0) == pytest.approx(choice.expected_error, abs=2e-3)
    # and the simulator run with the pick rings at it: spun up, held, read off the tip
    run = spin_up_and_hold(mu, choice.grid_points, choice.time_step, spin_up=8.0, hold=6.0,
                           offset=0.37, method=choice.method)
    assert abs(run.frequency / reference - 1.0) <= 0.01


def test_the_pick_follows_the_scene_not_the_thesis():
    scene = stiffened_scene(hub_radius=0.0)
    unit = spin_unit(scene.beam)
    slow = accuracy.choose(0.01, scene, 10.0 / unit)
    fast = accuracy.choose(0.01, scene, 50.0 / unit)
    # at mu = 50 the net stiffness is a small difference: the grid error is magnified
    assert fast.wall_per_simulated_second > slow.wall_per_simulated_second
    # the node's defaults (fd, N = 20) are far from 1 % there
    default = methods.compile_scene(scene, 20, 1e-3 / scene.beam.time_scale, 'fd-staggered')
    rate = 50.0 / unit * scene.beam.time_scale
    own = default.step_frequency(1, rate) / scene.beam.time_scale * unit
    assert own / math.sqrt(FLAPWISE[50.0] ** 2 - 2500.0) - 1.0 > 0.1


def test_the_pick_holds_the_first_frequency_with_a_tip_payload():
    scene = load_scene('scenes/payload.yaml')
    choice = accuracy.choose(0.01, scene, 1.0)
    nd = scene.beam.nondimensional()
    effects = scene.compiled_effects()
    exact = oracles.tip_mass_cantilever_frequencies(nd.slenderness, effects.payload_mass,
                                                    effects.payload_inertia, 2)
    own = _pick_model(choice, scene).step_frequencies(2, 0.0)
    assert abs(own[0] / exact[0] - 1.0) <= 0.01
    assert abs(own[0] / exact[0] - 1.0) == pytest.approx(choice.expected_error, abs=2e-3)


def test_the_pick_holds_the_first_frequencies_on_the_thesis():
    scene = load_scene('scenes/thesis.yaml')
    choice = accuracy.choose(0.01, scene, 1.0)
    nd = scene.beam.nondimensional()
    exact = oracles.cantilever_beta(2) ** 2 * math.sqrt(nd.slenderness)
    own = _pick_model(choice, scene).step_frequencies(2, 0.0)
    assert abs(own[0] / exact[0] - 1.0) <= 0.01
    tighter = accuracy.choose(0.001, scene, 1.0)
    assert tighter.wall_per_simulated_second >= choice.wall_per_simulated_second
    own = _pick_model(tighter, scene).step_frequencies(1, 0.0)
    assert abs(own[0] / exact[0] - 1.0) <= 0.001


def _thesis_pulse_error(scene, method, grid_points, time_step):
    """Give the RMS tip error of a model on the thesis pulse against the exact modal solution."""
    nd = scene.beam.nondimensional()
    te = cancelling_final_time(ModalBeam.build(nd, 1).frequency[0], math.pi / 2, 6)
    profile = rectangular_pulse(math.pi / 2 / te, te)
    dt = time_step / scene.beam.time_scale
    horizon = accuracy.DEFAULT_HORIZON / scene.beam.time_scale
    sim = methods.simulate(nd, profile, horizon, method, grid_points=grid_points, time_step=dt)
    exact = methods.exact_solution(nd, profile, horizon, time_step=dt, n_modes=60)
    return methods.relative_error(sim.tip_deflection, exact.tip_deflection)[1]


@pytest.mark.parametrize('target', [0.01, 0.005])
def test_the_pick_holds_the_tip_deflection_on_the_thesis_pulse(target):
    scene = load_scene('scenes/thesis.yaml')
    choice = accuracy.choose(target, scene, 10.0)
    assert choice.expected_tip_error <= target
    true = _thesis_pulse_error(scene, choice.method, choice.grid_points, choice.time_step)
    assert true <= target


@pytest.mark.parametrize('method,grid_points', [('fd-ghost', 14), ('fd-staggered', 40),
                                                ('thesis', 20)])
def test_the_tip_error_estimate_tracks_the_true_error_on_the_thesis_pulse(method, grid_points):
    # models a few percent off, where the frequency error alone says far less
    scene = load_scene('scenes/thesis.yaml')
    nd = scene.beam.nondimensional()
    te = cancelling_final_time(ModalBeam.build(nd, 1).frequency[0], math.pi / 2, 6)
    rates = (0.0, math.pi / 2 / te)            # the pulse's own spin range
    span = accuracy.DEFAULT_HORIZON / scene.beam.time_scale
    frequency, _, _, tip = accuracy.expected_error(scene, method, grid_points, 1e-3, rates,
                                                   span)
    true = _thesis_pulse_error(scene, method, grid_points, 1e-3)
    assert true > 0.005 and true > 3.0 * frequency
    assert tip == pytest.approx(true, rel=0.15)


def test_a_longer_horizon_asks_for_more():
    scene = load_scene('scenes/payload.yaml')
    short = accuracy.choose(0.01, scene, 1.0, horizon=1.0)
    long = accuracy.choose(0.01, scene, 1.0, horizon=60.0)
    assert long.wall_per_simulated_second > short.wall_per_simulated_second
    assert long.expected_tip_error <= 0.01 and long.horizon == 60.0


def test_every_registered_method_is_a_candidate():
    scene = load_scene('scenes/thesis.yaml')
    for name in methods.METHODS:
        choice = accuracy.choose(0.01, scene, 1.0, (name,))
        assert choice.method == name and choice.expected_error <= 0.01


@pytest.mark.parametrize('target,says', [(1e-9, 'most accurate'), (1.5, 'fraction')])
def test_an_unreachable_or_invalid_target_is_refused_with_what_can_be_had(target, says):
    with pytest.raises(accuracy.AccuracyError, match=says):
        accuracy.choose(target, load_scene('scenes/thesis.yaml'), 1.0)


@pytest.mark.parametrize('horizon', [0.0, -1.0, float('inf')])
def test_an_invalid_horizon_is_refused(horizon):
    with pytest.raises(accuracy.AccuracyError, match='horizon'):
        accuracy.choose(0.01, load_scene('scenes/thesis.yaml'), 1.0, horizon=horizon)


def test_the_simulator_takes_an_accuracy_target_instead_of_a_grid(make_sim):
    sim = make_sim(accuracy_target=0.01, scene='scenes/fast_spin.yaml', max_velocity=20.0,
                   accuracy_horizon=3.0)
    choice = accuracy.choose(0.01, load_scene('scenes/fast_spin.yaml'), 20.0, horizon=3.0)
    plant = sim.node.engine.plant
    assert (plant.method, plant.grid_points, plant.time_step) == \
        (choice.method, choice.grid_points, choice.time_step)


def test_the_pick_says_the_measured_linear_model_error_and_the_remedy_below_it():
    scene = load_scene('scenes/thesis.yaml')
    rows = model_form.table()
    choice = accuracy.choose(0.01, scene, 10.0)
    # a jump to 10 rad/s would bend the beam far past the validity limit, where the node stops
    assert choice.amplitude == pytest.approx(VALIDITY_LIMIT)
    assert choice.model_form_error == pytest.approx(model_form.linear_model_error(VALIDITY_LIMIT))
    assert choice.linear_limit == pytest.approx(model_form.deflection_for(0.01))
    said = choice.describe(0.01)
    assert 'geometrically exact beam' in said and model_form.TABLE in said
    assert 'WARNING' not in said and 'Exudyn' not in said
    tight_target = 0.5 * min(gap for _, gap in rows if gap > 0)
    tight = accuracy.choose(tight_target, scene, 10.0)
    said = tight.describe(tight_target)
    assert f'WARNING: the target {tight_target:.3g} cannot be met by the linear model' in said
    assert 'large_deflection' in said
    # a slow scene bends little: the linear model's own error is smaller there
    slow = accuracy.choose(0.01, scene, 0.05)
    assert slow.amplitude < VALIDITY_LIMIT
    assert slow.model_form_error < choice.model_form_error


@pytest.mark.parametrize('scene_file,max_rate,target', [
    ('scenes/thesis.yaml', 10.0, 0.01), ('scenes/thesis.yaml', 10.0, 0.003),
    ('scenes/fast_spin.yaml', 20.0, 0.01), ('scenes/payload.yaml', 10.0, 0.005)])
def test_every_pick_lies_on_the_pareto_front_of_the_cost_table(scene_file, max_rate, target):
    # nothing in config/step_cost.csv is cheaper than the pick and at least as accurate
    scene = load_scene(scene_file)
    pick = accuracy.choose(target, scene, max_rate)
    judged = max(pick.expected_error, pick.expected_tip_error)
    costs = accuracy.step_costs()
    rates = accuracy.spin_range(scene, max_rate)
    span = pick.horizon / scene.beam.time_scale
    cheaper = 0
    for (method, n, dt_ms, drive), _ in costs.items():
        if drive != scene.drive or (n not in accuracy.GRIDS) \
                or dt_ms * 1e-3 not in accuracy.TIME_STEPS:
            continue
        dt = dt_ms * 1e-3
        if accuracy._wall(costs, method, n, dt, drive) >= pick.wall_per_simulated_second:
            continue
        estimate = accuracy.expected_error(scene, method, n, dt, rates, span)
        if estimate is None:
            continue
        cheaper += 1
        assert max(estimate[0], estimate[3]) > judged, (method, n, dt_ms, estimate, pick)
    assert pick.wall_per_simulated_second > 0
