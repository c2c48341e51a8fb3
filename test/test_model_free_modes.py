"""
A torque-driven arm's natural frequencies are those of the beam on a free hub.

With the torque given, nothing holds the hub: its elastic modes are those of
the beam on a hub free to turn, well above the clamped ones for the thesis's
light hub (the first by 53 %: issue 25).  Checked against the free-hub
frequency equation (test/oracles.py), with and without a tip body, and
against the ringing of a free arm stepped by the torque drive.
"""
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.fd import FDModel
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.scene import load_scene
import numpy as np
import oracles
import pytest

SCENES = Path(__file__).resolve().parent.parent / 'config' / 'scenes'
THESIS = load_scene(SCENES / 'thesis.yaml')
PAYLOAD = load_scene(SCENES / 'payload.yaml')
BEAM = THESIS.beam.nondimensional()
# the models' discretisation error on the first three modes at these grids
MODELS = [(HermiteModel, 20, 1e-4), (HermiteModel, 120, 1e-7), (FDModel, 300, 2e-4)]


def _free_oracle(effects=Effects(), count=3, beam=BEAM):
    return oracles.free_hub_frequencies(beam.slenderness, beam.hub_inertia, beam.hub_radius,
                                        count, effects.payload_mass, effects.payload_inertia)


@pytest.mark.parametrize('model, grid, tolerance', MODELS)
def test_free_hub_frequencies_match_the_free_hub_equation(model, grid, tolerance):
    got = model.build(BEAM, grid, 1.0).natural_frequencies(3, hub='free')
    assert np.allclose(got, _free_oracle(), rtol=tolerance, atol=0.0), got / _free_oracle() - 1


def test_free_hub_frequencies_with_a_tip_body():
    effects = PAYLOAD.compiled_effects()
    got = HermiteModel.build(BEAM, 40, 1.0, effects=effects).natural_frequencies(3, hub='free')
    assert np.allclose(got, _free_oracle(effects), rtol=1e-5), got / _free_oracle(effects) - 1


def test_a_torque_driven_scene_rings_at_the_free_frequencies():
    model = methods.compile_scene(PAYLOAD, 20, 1.0)
    frequencies = methods.scene_frequencies(PAYLOAD, model, 2)
    assert frequencies.drive == 'torque'
    expected = _free_oracle(PAYLOAD.compiled_effects(), 2, PAYLOAD.beam.nondimensional())
    assert np.allclose(frequencies.driven, expected, rtol=1e-4)
    # the clamped values, labelled: the first is 76 % below (the hub is light)
    assert frequencies.clamped[0] < 0.3 * frequencies.driven[0]


def test_a_velocity_driven_scene_rings_at_the_clamped_frequencies():
    model = methods.compile_scene(THESIS, 20, 1.0)
    frequencies = methods.scene_frequencies(THESIS, model, 2)
    clamped = oracles.cantilever_beta(2) ** 2 * np.sqrt(BEAM.slenderness)
    assert np.allclose(frequencies.driven, clamped, rtol=1e-4)
    assert frequencies.free[0] > 2.0 * frequencies.clamped[0]     # 7.54 / 3.52: the thesis hub


def test_a_free_arm_stepped_by_torque_rings_at_the_first_free_frequency():
    # released from the first free mode's shape, no torque: the tip oscillates
    # at the free frequency, not at the clamped one
    w_free, shapes = HermiteModel.build(BEAM, 20, 1.0).modes(1, hub='free')
    period = 2 * np.pi / w_free[0]
    model = HermiteModel.build(BEAM, 20, period / 400)
    state = model.initial_state()
    state.v = 1e-3 * shapes[:, 0] / abs(shapes[model.deflection_index[-1], 0])
    tip = []
    for _ in range(800):
        model.step_torque(state, 0.0)
        tip.append(model.tip_deflection(state))
    tip = np.array(tip)
    crossings = np.flatnonzero(np.diff(np.sign(tip)) != 0)
    measured = (crossings[-1] - crossings[0]) / (len(crossings) - 1) * 2 * model.time_step
    assert abs(measured / period - 1.0) < 0.01, measured / period


def test_an_unknown_hub_is_refused():
    with pytest.raises(ValueError, match='hub must be one of clamped, free'):
        HermiteModel.build(BEAM, 8, 1.0).natural_frequencies(1, hub='pinned')
