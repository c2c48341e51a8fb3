"""Residual vibration under frequency error, and the robust choice of shape (no ROS)."""
import dataclasses
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.nodes.trajectory_node import describe_plan
from flexbeam_sim.nodes.trajectory_node import make_plan
from flexbeam_sim.nodes.trajectory_node import PARAMETERS
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import planner
from flexbeam_sim.planning import sensitivity
from flexbeam_sim.planning.planner import PlanError
from flexbeam_sim.planning.planner import PlanningModel
from flexbeam_sim.planning.shapers import extra_insensitive
from flexbeam_sim.planning.shapers import SHAPERS
import numpy as np
import pytest

BEAM = load_beam(default_beam_file())
EXACT = PlanningModel(BEAM)
ANGLE = math.pi / 2


def true_residual(plan, error):
    """
    Return the first mode's residual tip amplitude (m) by the full modal simulation.

    The oracle: the plan's command on the beam with E scaled by (1 + error)^2, 8 modes.
    """
    beam = dataclasses.replace(BEAM, youngs_modulus=BEAM.youngs_modulus * (1 + error) ** 2)
    ts = beam.time_scale
    nd = beam.nondimensional()
    profile = VelocitySteps(tuple(t / ts for t in plan.profile.times),
                            tuple(r * ts for r in plan.profile.rates))
    solution = methods.exact_solution(nd, profile, plan.duration / ts * 1.01, n_modes=8,
                                      residual_modes=1)
    return float(solution.residual[0]) * abs(ModalBeam.build(nd, 1).tip[0]) * BEAM.length


@pytest.mark.parametrize('shape', planner.SHAPES)
def test_residual_under_frequency_error_matches_the_modal_simulation(shape):
    plan = planner.plan_maneuver(EXACT, ANGLE, k=6, shape=shape)
    errors = [-0.1, -0.05, 0.0, 0.05, 0.1]
    result = sensitivity.sensitivity(plan, errors)
    assert result.amplitude[2] == pytest.approx(plan.residual[0], rel=1e-6, abs=1e-12)
    for error, amplitude in zip(errors, result.amplitude):
        assert amplitude == pytest.approx(true_residual(plan, error), rel=1e-6, abs=1e-12)


def test_the_unshaped_reference_is_the_worst_phase_pulse():
    # a rectangular pulse half a period longer than the cancelling one sits at the envelope
    plan = planner.cancelling_pulse(EXACT, ANGLE, k=6)
    frequency = sensitivity.residual_fraction(plan, [0.0, 1.0 / 12.0])
    assert frequency[0] < 1e-12
    # the mode makes 6 periods during te: 6.5 at +1/12 of frequency, the worst phase,
    # up to the spin's shift of kappa and the 2 rate / w envelope's approximation
    assert frequency[1] == pytest.approx(1.0, abs=0.01)


def test_band_of_the_rectangular_pulse_is_the_closed_form():
    # |sin(k pi (1 + e))| < 5 % for a pulse of k periods: |e| < asin(0.05) / (k pi)
    plan = planner.cancelling_pulse(EXACT, ANGLE, k=6)
    lo, hi = sensitivity.band_width(plan)
    half = math.asin(0.05) / (6 * math.pi)
    assert -lo == pytest.approx(half, rel=0.02) and hi == pytest.approx(half, rel=0.02)


def test_ei_is_wider_than_zvd_and_zvd_wider_than_zv():
    # on a pulse near its worst phase (6.4 periods), the shaper decides
    bands = {}
    for shape in ('zv', 'zvd', 'ei'):
        plan = planner.plan_maneuver(EXACT, ANGLE, final_time=5.3, shape=shape)
        lo, hi = sensitivity.band_width(plan)
        bands[shape] = hi - lo
        # EI accepts up to its tolerance at the design frequency, the others nothing
        assert sensitivity.residual_fraction(plan, [0.0])[0] <= (0.05 if shape == 'ei' else 1e-9)
    assert bands['ei'] > 1.2 * bands['zvd'] > 1.2 * bands['zv'] > 0.0


def test_ei_amplitudes():
    amplitudes = extra_insensitive(0.05)
    assert sum(amplitudes) == pytest.approx(1.0, rel=1e-15)
    assert amplitudes == SHAPERS['ei'] == pytest.approx((0.2625, 0.475, 0.2625))
    with pytest.raises(ValueError, match='tolerance'):
        extra_insensitive(0.0)


def test_robust_picks_the_shortest_plan_that_keeps_the_residual_under_the_threshold():
    band, threshold = 0.05, 0.05
    chosen = sensitivity.robust_plan(EXACT, ANGLE, band, threshold)
    errors = np.linspace(-band, band, 41)
    assert np.max(sensitivity.residual_fraction(chosen, errors)) <= threshold
    # brute force over every shape and the k that give shorter maneuvers
    for shape in planner.SHAPES:
        for k in range(1, 4):
            try:
                plan = planner.plan_maneuver(EXACT, ANGLE, k=k, shape=shape)
            except PlanError:
                continue
            if plan.duration < chosen.duration * (1 - 1e-3):
                assert np.max(sensitivity.residual_fraction(plan, errors)) > threshold, (shape, k)
    assert 'chosen as the shortest' in chosen.describe()


def test_robust_with_a_fixed_final_time_only_chooses_the_shape():
    chosen = sensitivity.robust_plan(EXACT, ANGLE, 0.1, 0.05, final_time=5.0)
    assert chosen.final_time == 5.0
    assert sensitivity.worst_fraction(chosen, 0.1) <= 0.05
    for shape in planner.SHAPES:
        plan = planner.plan_maneuver(EXACT, ANGLE, final_time=5.0, shape=shape)
        if plan.duration < chosen.duration * (1 - 1e-3):
            assert sensitivity.worst_fraction(plan, 0.1) > 0.05, shape
    assert chosen.shape != 'rectangular'


@pytest.mark.parametrize('kwargs, reason', [
    ({'band': 0.3, 'threshold': 0.001, 'final_time': 5.0, 'shapes': ('rectangular', 'zv')},
     'no shape keeps mode 1 under 0.1%'),
    ({'band': -0.1, 'threshold': 0.05}, 'band must be'),
    ({'band': 0.1, 'threshold': 0.0}, 'threshold must be'),
    ({'band': 0.1, 'threshold': 0.05, 'shapes': ('square',)}, 'unknown shape'),
])
def test_robust_refusals_say_why(kwargs, reason):
    with pytest.raises(PlanError, match=reason):
        sensitivity.robust_plan(EXACT, ANGLE, **kwargs)


def node_settings(**changes):
    settings = {name: default for name, (default, _) in PARAMETERS.items()}
    settings.update(simulator='', **changes)
    return settings


def test_the_printed_plan_shows_every_shape_at_the_frequency_errors():
    settings = node_settings(compare_shapes=True)
    plan = make_plan(settings)
    text = describe_plan(plan, settings)
    for expected in ('-10%', '-5%', '+5%', '+10%', 'band < 5%', 'duration'):
        assert expected in text
    for shape in planner.SHAPES:
        assert f'    {shape} ' in text
    rectangular = next(line for line in text.splitlines() if line.startswith('    rectangular'))
    assert '4.981s' in rectangular and '81.0%' in rectangular


def test_the_node_plans_robustly_when_asked():
    settings = node_settings(robust=True, band=0.05, threshold=0.05)
    plan = make_plan(settings)
    assert sensitivity.worst_fraction(plan, 0.05) <= 0.05
    assert plan.duration < make_plan(node_settings(shape='zvd')).duration
