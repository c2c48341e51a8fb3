"""
The LQR and its observer (planning/lqr.py): stable on the model, settling on it, counted in steps.

The closed loop is checked on the discrete reduced model (plant and
observer together) and then on the package's own simulator, in process.
"""
import math

from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning.lqr import closed_loop
from flexbeam_sim.planning.lqr import Design
from flexbeam_sim.planning.lqr import LQRLaw
from flexbeam_sim.planning.lqr import reduced_model
from flexbeam_sim.planning.lqr import reference
from flexbeam_sim.sim.simulator import Simulator
import numpy as np
import pytest

PERIOD = 1e-3


@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors', 'damped', 'payload'])
def test_the_closed_loop_is_stable_on_the_model(scene):
    law = LQRLaw(load_scene(f'scenes/{scene}.yaml'), PERIOD, 0.5)
    loop = closed_loop(law.model, law.gain, law.observer)
    assert np.max(np.abs(np.linalg.eigvals(loop))) < 1.0
    open_loop = np.max(np.abs(np.linalg.eigvals(law.model.ad)))
    assert open_loop >= 1.0 - 1e-12        # the arm alone does not come to rest


def test_the_reduced_model_has_the_beams_frequencies():
    model = reduced_model(load_scene('scenes/thesis.yaml'), PERIOD, modes=2)
    # the clamped beam's first mode of the thesis beam, beta_1 = 1.8751
    beam = load_scene('scenes/thesis.yaml').beam
    exact = 1.8751 ** 2 * math.sqrt(beam.youngs_modulus * beam.second_moment
                                    / (beam.density * beam.area)) / beam.length ** 2
    assert model.frequencies[0] == pytest.approx(exact, rel=1e-3)


def test_the_loop_settles_on_the_reduced_model():
    """From an angle error and a bent beam the model's loop settles in counted steps."""
    law = LQRLaw(load_scene('scenes/thesis.yaml'), PERIOD, 0.0)
    loop = closed_loop(law.model, law.gain, law.observer)
    n = len(law.model.ad)
    state = np.zeros(2 * n)
    state[0], state[1] = 0.2, 1e-3      # angle off, first mode bent; the estimate at rest
    for _ in range(6000):
        state = loop @ state
    angle, tip = law.model.c @ state[:n]
    assert abs(angle) < 1e-3 and abs(tip) < 1e-4      # rad, m: from 0.2 rad and a 1.5 mm tip


def test_the_law_turns_the_simulated_arm_and_leaves_the_tip_under_a_millimetre():
    scene = load_scene('scenes/thesis.yaml')
    law = LQRLaw(scene, PERIOD, math.pi / 2, duration=3.0)
    sim = Simulator(scene='scenes/thesis.yaml', publish_rate=1.0 / PERIOD)
    obs = sim.reset()
    tips = []
    for _ in range(6000):
        obs = sim.step(torque=law.torque(obs.hub_angle, obs.tip_deflection))
        tips.append(abs(obs.truth.tip_deflection))
    assert obs.fault is None
    assert max(tips[4000:]) < 1e-3
    assert abs(obs.truth.hub_angle - math.pi / 2) < 1e-3
    assert max(tips) > 5e-3            # the maneuver really bent the beam


def test_the_torque_is_clipped_to_the_designs_limit():
    law = LQRLaw(load_scene('scenes/thesis.yaml'), PERIOD, 10.0, design=Design(max_torque=0.002))
    assert law.torque(0.0, 0.0) == 0.002


def test_the_reference_is_rest_to_rest():
    assert reference(1.0, 2.0, 0.0) == (0.0, 0.0, 0.0)
    assert reference(1.0, 2.0, 2.0) == (1.0, 0.0, 0.0)
    angle, rate, _ = reference(1.0, 2.0, 1.0)
    assert angle == pytest.approx(0.5) and rate == pytest.approx(30 / 16 / 2.0 * 1.0)
    assert reference(1.0, 0.0, 0.0) == (1.0, 0.0, 0.0)


@pytest.mark.parametrize('bad, match', [({'modes': 0}, 'modes'), ({'period': 0.0}, 'period')])
def test_bad_design_arguments_are_refused_by_name(bad, match):
    kwargs = {'modes': 2, 'period': PERIOD, **bad}
    with pytest.raises(ValueError, match=match):
        reduced_model(load_scene('scenes/thesis.yaml'), **kwargs)
