"""
The LQR and its observer (planning/lqr.py): stable on the model, settling on it, counted in steps.

The closed loop is checked on the discrete reduced model (plant and
observer together) and then on the package's own simulator, in process.
"""
from dataclasses import replace
import math

from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.scene import resolve_scene
from flexbeam_sim.planning.lqr import closed_loop
from flexbeam_sim.planning.lqr import Design
from flexbeam_sim.planning.lqr import design_for
from flexbeam_sim.planning.lqr import LQRLaw
from flexbeam_sim.planning.lqr import reduced_model
from flexbeam_sim.planning.lqr import reference
from flexbeam_sim.sim.simulator import Simulator
import numpy as np
import pytest
import yaml

PERIOD = 1e-3


FACTORS = (0.9, 1.0, 1.1)          # the beam's frequencies, as a fraction of the design's


def _plant(scene, factor, modes):
    return reduced_model(load_scene(f'scenes/{scene}.yaml'), PERIOD, modes,
                         frequency_factor=factor)


def _run(law, plant, state, steps):
    """
    Run `law` on the linear `plant` from `state`, its sensors as the law's scene has them.

    A sample of the plant every `sample_steps` periods, delivered `delay`
    periods late and held; no noise.  Gives the plant's states and, after
    each call, the law's estimates of the last `delay` + 1 periods and the
    torque it applies.
    """
    d, m = law.delay, law.sample_steps
    states, estimates, applied = [state], [], []
    held = plant.c @ state
    for k in range(steps):
        if k:
            states.append(plant.ad @ states[-1] + plant.bd[:, 0] * law.last)
            if k >= d and (k - d) % m == 0:
                held = plant.c @ states[k - d]
        law.torque(held[0] - law.half_count, held[1])
        estimates.append(list(law._history))
        applied.append(np.array([law.last]))
    return states, estimates, applied


def _unclipped(scene):
    scene = load_scene(f'scenes/{scene}.yaml')
    return LQRLaw(scene, PERIOD, 0.0, design=replace(design_for(scene), max_torque=1e3))


@pytest.mark.parametrize('factor', FACTORS)
@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors', 'damped', 'payload'])
def test_the_closed_loop_is_stable_on_all_three_plants(scene, factor):
    """Designed on the nominal beam, stable on it and on beams 10 % softer and stiffer."""
    law = LQRLaw(load_scene(f'scenes/{scene}.yaml'), PERIOD, 0.5)
    plant = _plant(scene, factor, law.design.modes)
    assert np.max(np.abs(np.linalg.eigvals(closed_loop(plant, law)))) < 1.0
    open_loop = np.max(np.abs(np.linalg.eigvals(plant.ad)))
    assert open_loop >= 1.0 - 1e-12        # the arm alone does not come to rest


@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors'])
def test_the_loop_matrix_is_what_the_law_does(scene):
    """closed_loop, the matrix the stability test checks, against the law run step by step."""
    law = _unclipped(scene)
    plant = _plant(scene, 0.9, 3)           # another beam, another mode: not the law's model
    state = np.zeros(len(plant.ad))
    state[0], state[1], state[5] = 0.01, 1e-3, 0.05
    d, m = law.delay, law.sample_steps
    states, estimates, applied = _run(law, plant, state, d + 4 * m + 1)
    loop = closed_loop(plant, law)
    for k in range(d + m, d + 3 * m + 1, m):            # calls that corrected with a sample
        now = np.concatenate([*states[k - d:k + 1], *estimates[k], applied[k]])
        later = np.concatenate([*states[k + m - d:k + m + 1], *estimates[k + m],
                                applied[k + m]])
        assert np.allclose(loop @ now, later, rtol=1e-9, atol=1e-12 * np.max(np.abs(later)))
    if scene == 'noisy_sensors':
        assert (m, d) == (20, 3)             # its 50 Hz sensors, 3 ms late, at 1 kHz


@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors'])
def test_the_observer_converges(scene):
    """From a wrong estimate (the arm off and bent, the estimate at rest) on the design's model."""
    law = _unclipped(scene)
    state = np.zeros(len(law.model.ad))
    state[0], state[1], state[4] = 0.05, 2e-3, 0.1
    states, estimates, _ = _run(law, law.model, state, 6000)
    errors = [np.linalg.norm(law.model.c @ (x - e[-1])) for x, e in zip(states, estimates)]
    assert errors[0] > 1e-3
    assert max(errors[-law.sample_steps:]) < 1e-4 * errors[0]


def test_the_reduced_model_has_the_beams_frequencies():
    model = reduced_model(load_scene('scenes/thesis.yaml'), PERIOD, modes=2)
    # the clamped beam's first mode of the thesis beam, beta_1 = 1.8751
    beam = load_scene('scenes/thesis.yaml').beam
    exact = 1.8751 ** 2 * math.sqrt(beam.youngs_modulus * beam.second_moment
                                    / (beam.density * beam.area)) / beam.length ** 2
    assert model.frequencies[0] == pytest.approx(exact, rel=1e-3)


def test_the_loop_settles_on_the_reduced_model():
    """From an angle error and a bent beam the model's loop settles in counted steps."""
    law = _unclipped('thesis')
    state = np.zeros(len(law.model.ad))
    state[0], state[1] = 0.2, 1e-3      # angle off, first mode bent; the estimate at rest
    states, _, _ = _run(law, law.model, state, 6000)
    angle, tip = law.model.c @ states[-1]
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


def _softer(scene, folder):
    """Write the scene with the beam's every frequency 10 % low (E x 0.81); give its path."""
    path = resolve_scene(f'scenes/{scene}.yaml')
    data = yaml.safe_load(path.read_text())
    beam_file = data.pop('beam_file', None)
    if beam_file is not None:
        data.update(yaml.safe_load((path.parent / beam_file).read_text()))
    data['beam']['youngs_modulus'] = float(data['beam']['youngs_modulus']) * 0.81
    target = folder / f'{scene}_softer.yaml'
    target.write_text(yaml.safe_dump(data))
    return str(target)


@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors'])
def test_on_a_beam_10_percent_softer_the_tip_settles_under_a_millimetre(scene, tmp_path):
    """Designed for the nominal beam, run on the softer one: the frequency error PD tolerates."""
    law = LQRLaw(load_scene(f'scenes/{scene}.yaml'), PERIOD, math.pi / 2, duration=3.0)
    sim = Simulator(scene=_softer(scene, tmp_path), publish_rate=1.0 / PERIOD)
    obs = sim.reset()
    tips = []
    for _ in range(8000):
        obs = sim.step(torque=law.torque(obs.hub_angle, obs.tip_deflection))
        tips.append(abs(obs.truth.tip_deflection))
    assert obs.fault is None
    assert max(tips[5000:]) < 1e-3
    assert abs(obs.truth.hub_angle - math.pi / 2) < 2e-3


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
