"""
The model interface: every method and the rigid arm implement it.

A compiled model is never written, so states can share it.
"""
import dataclasses
import math
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.base import ArmModel
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np
import pytest

SCENES = Path(__file__).resolve().parent.parent / 'config' / 'scenes'


# what a model must define itself: the models subclass ArmModel (to inherit the None
# of the optional hooks), so isinstance alone would pass a model that left one out
REQUIRED = sorted(name for name, value in vars(ArmModel).items()
                  if not name.startswith('_') and (callable(value) or isinstance(value, property)))


def assert_implements(model):
    assert isinstance(model, ArmModel)
    inherited = [name for name in REQUIRED if getattr(type(model), name) is vars(ArmModel)[name]]
    assert not inherited, f'{type(model).__name__} leaves {inherited} to the Protocol'
    assert isinstance(model.time_step, float)


def test_the_interface_lists_what_a_model_must_define():
    assert {'step_angle', 'step_torque', 'flat_state', 'tip_row', 'unknowns'} <= set(REQUIRED)
    hooks = ('transition', 'momentum_form', 'finish_held_step', 'step_rates')
    assert not set(hooks) & set(REQUIRED) and all(vars(ArmModel)[h] is None for h in hooks)


@pytest.mark.parametrize('scene', ['rigid', 'thesis', 'fast_spin', 'coupled', 'payload'])
def test_every_scene_model_implements_the_interface(scene):
    plant = Plant(load_scene(SCENES / f'{scene}.yaml'), 20, 1e-3)
    assert_implements(plant.model)
    state = plant.model.initial_state(0.5)
    assert state.theta == state.theta_prev == 0.5 and state.step == 0
    motion = plant.model.beam_motion(state)
    assert motion.position[0] == 0.0 and motion.position[-1] == 1.0
    assert np.all(np.diff(motion.position) >= 0.0) and not np.any(motion.deflection)
    assert plant.model.is_finite(state)


@pytest.mark.parametrize('method', list(methods.METHODS))
def test_every_method_implements_the_interface(method):
    beam = load_scene(SCENES / 'thesis.yaml').beam.nondimensional()
    model = methods.compile_model(beam, 20, 0.05, method)
    assert_implements(model)
    assert model.step_frequency(1) == pytest.approx(model.natural_frequencies(1)[0], rel=1e-3)


def _run(model, state, steps, drive):
    tips = []
    for j in range(steps):
        drive(model, state, j)
        tips.append(model.tip_deflection(state))
    return np.array(tips)


_FIRST_FREQUENCY = {}


def _first_frequency(model):
    # a compiled model never changes, so neither does its frequency; an
    # eigensolve at every step cost more than the steps themselves
    known = _FIRST_FREQUENCY.get(id(model))
    if known is None or known[0] is not model:
        known = _FIRST_FREQUENCY[id(model)] = (model, model.natural_frequencies(1)[0])
    return known[1]


def _spin_up(model, state, j):
    # a spin-up to half the first frequency in 200 steps, then a hold: the
    # stiffened model refactors along the way
    rate = 0.5 * _first_frequency(model)
    t, ramp = (j + 1) * model.time_step, 200 * model.time_step
    angle = rate * (t * t / (2 * ramp) if t < ramp else t - ramp / 2)
    model.step_angle(state, angle)


def _push(model, state, j):
    model.step_torque(state, 1e-2 * model.rigid_inertia * math.sin(j / 30.0) / model.time_step)


@pytest.mark.parametrize('method', ['fd-staggered', 'hermite'])
@pytest.mark.parametrize('scene, drive', [('fast_spin', _spin_up), ('coupled', _spin_up),
                                          ('payload', _push), ('thesis', _spin_up)])
def test_two_states_stepped_alternately_on_one_model_match_each_alone(scene, drive, method):
    model = Plant(load_scene(SCENES / f'{scene}.yaml'), 20, 1e-3, method).model
    alone_a = _run(model, model.initial_state(), 600, drive)
    alone_b = _run(model, model.initial_state(), 600, lambda m, s, j: drive(m, s, 2 * j))
    a, b = model.initial_state(), model.initial_state()
    together_a, together_b = [], []
    for j in range(600):
        drive(model, a, j)
        together_a.append(model.tip_deflection(a))
        drive(model, b, 2 * j)
        together_b.append(model.tip_deflection(b))
    assert np.array_equal(alone_a, together_a) and np.array_equal(alone_b, together_b)
    assert np.all(np.isfinite(alone_a)) and np.max(np.abs(alone_a)) > 0.0
    assert not np.array_equal(alone_a, alone_b)


def test_the_compiled_model_is_frozen_and_the_factors_live_in_the_state():
    model = Plant(load_scene(SCENES / 'fast_spin.yaml'), 20, 1e-3, 'fd-staggered').model
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.time_step = 2e-3
    state = model.initial_state()
    assert state.factors is model.rest_factors
    for j in range(200):
        model.step_angle(state, 0.5 * (j + 1) * model.time_step)
    assert state.factors is not model.rest_factors and model.rest_factors.spin2 == 0.0
    assert model.initial_state().factors is model.rest_factors


def test_the_compiled_hermite_model_is_not_written_and_its_stage_cache_lives_in_the_state():
    model = Plant(load_scene(SCENES / 'fast_spin.yaml'), 20, 1e-3, 'hermite').model
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.time_step = 2e-3
    before = {name: (value, dict(value) if isinstance(value, dict) else None)
              for name, value in vars(model).items()}
    state = model.initial_state()
    for j in range(200):
        _spin_up(model, state, j)
    for j in range(50):
        _push(model, state, j)
    assert len(state.stages) > 1        # the rates of the spin-up and of the push
    for name, value in vars(model).items():
        assert value is before[name][0], name
        if before[name][1] is not None:
            assert value == before[name][1], name
    assert model.initial_state().stages == {}
    copy = state.copy()
    assert copy.stages == state.stages and copy.stages is not state.stages


def test_a_model_without_extension_has_no_coupling_component():
    thesis = Plant(load_scene(SCENES / 'thesis.yaml'), 20, 1e-3, 'fd-staggered').model
    coupled = Plant(load_scene(SCENES / 'coupled.yaml'), 20, 1e-3, 'fd-staggered').model
    assert thesis.couplings == () and len(coupled.couplings) == 1
