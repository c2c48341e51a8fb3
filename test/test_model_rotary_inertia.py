"""
One rotary inertia: the in-plane Rayleigh beam against an independent frequency solver.

A section turning in the plane of rotation by theta + v' has the kinetic
energy 1/2 rho I (thetadot + v_t')^2; the thesis's small-angle kinematics
add 1/2 rho I (thetadot v')^2, kept as `effects.rotary_inertia_form:
thesis` (docs/numerics.md, "One rotary inertia").  On a stubby beam at a
high spin the two differ by 1.5 % in the first in-plane frequency, against
the Chebyshev solution of the Rayleigh beam's equation (test/oracles.py).
"""
import dataclasses
import math
from pathlib import Path

from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import effects_from_mapping
from flexbeam_sim.model.fd import FDModel
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.scene import load_scene
import numpy as np
import oracles
import pytest

THESIS = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'thesis.yaml')
SLENDERNESS = 4e-3                  # I* of a stubby beam: its section's inertia matters
BEAM = dataclasses.replace(THESIS.beam.nondimensional(), slenderness=SLENDERNESS)
SPIN = 8.0 * math.sqrt(SLENDERNESS)     # 8 in units sqrt(EI/(rho A L^4))
# the models' discretisation error at these grids, well below the 1.5 % between forms
MODELS = [(HermiteModel, 32, 2e-6), (FDModel, 400, 1e-4)]


def _oracle(form):
    return oracles.rotating_rayleigh_in_plane_frequencies(SLENDERNESS, SPIN, BEAM.hub_radius,
                                                          2, form)


def test_the_two_forms_differ_enough_to_tell_apart():
    gap = _oracle('thesis')[0] / _oracle('consistent')[0] - 1.0
    assert -0.016 < gap < -0.014, gap


@pytest.mark.parametrize('model, grid, tolerance', MODELS)
@pytest.mark.parametrize('form', ['consistent', 'thesis'])
def test_in_plane_frequencies_at_high_spin_match_the_rayleigh_beam(model, grid, tolerance,
                                                                   form):
    effects = Effects(rotary_inertia=True, centrifugal_stiffening=True,
                      rotary_inertia_form=form)
    got = model.build(BEAM, grid, 1.0, effects=effects).natural_frequencies(2, SPIN)
    assert np.allclose(got, _oracle(form), rtol=tolerance, atol=0.0), got / _oracle(form) - 1


@pytest.mark.parametrize('model, grid, tolerance', MODELS)
def test_the_default_form_is_the_consistent_one(model, grid, tolerance):
    effects = Effects(rotary_inertia=True, centrifugal_stiffening=True)
    got = model.build(BEAM, grid, 1.0, effects=effects).natural_frequencies(1, SPIN)
    assert abs(got[0] / _oracle('consistent')[0] - 1.0) < tolerance


def test_the_consistent_form_adds_no_spin_inertia_from_the_slopes():
    # J(x) = J0 + x.G x: with the consistent form the section's rotary inertia
    # adds rho I L to J0 and nothing that depends on the shape
    model = HermiteModel.build(BEAM, 8, 1.0, effects=Effects(rotary_inertia=True))
    bare = HermiteModel.build(BEAM, 8, 1.0)
    x = np.linspace(0.1, 1.0, model.unknowns) * 1e-3
    assert math.isclose(model._inertia(x) - model._inertia(0 * x),
                        bare._inertia(x) - bare._inertia(0 * x), rel_tol=1e-12)


def test_a_scene_names_the_form():
    scene = effects_from_mapping({'rotary_inertia': True, 'rotary_inertia_form': 'thesis'},
                                 None, 'scene.yaml')
    assert scene.compiled(THESIS.beam).rotary_inertia_form == 'thesis'
    assert 'rotary_inertia_form thesis' in scene.describe()
    default = effects_from_mapping({'rotary_inertia': True}, None, 'scene.yaml')
    assert default.compiled(THESIS.beam).rotary_inertia_form == 'consistent'


@pytest.mark.parametrize('section, field', [
    ({'rotary_inertia': True, 'rotary_inertia_form': 'exact'}, 'effects.rotary_inertia_form'),
    ({'rotary_inertia': True, 'rotary_inertia_form': True}, 'effects.rotary_inertia_form'),
    ({'rotary_inertia_form': 'thesis'}, 'effects.rotary_inertia_form'),
])
def test_a_bad_form_is_refused_by_name(section, field):
    with pytest.raises(ParameterError, match=field):
        effects_from_mapping(section, None, 'scene.yaml')
