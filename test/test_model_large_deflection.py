"""
The large-deflection effect: a geometrically exact beam on the hub (model/large_deflection.py).

Checked four ways: as the amplitude goes to 0 it is the linear Hermite
model with centrifugal stiffening, to rounding (the gap falls as the
amplitude squared); a free beam released from a 10 % deflection keeps its
energy to the scheme's order; the time error falls at order 4 against the
same grid at a tiny step; and its static tip under a dead tip load is the
elastica's elliptic-integral solution (test/oracles.py), which uses
nothing of the package.
"""
import math

from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import effects_from_mapping
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.large_deflection import LargeDeflectionModel
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.methods import compile_model
from flexbeam_sim.model.methods import simulate
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.transition import takes_products
from large_deflection_cases import BEAM, bent, LINEAR, ON, T
import numpy as np
import oracles
import pytest


def test_linear_limit_to_rounding():
    # the same maneuver scaled down: the gap to the linear model falls as amplitude^2
    h = 2e-3 / T
    gaps = []
    for angle in (0.05, 0.005, 0.0005, 5e-8):
        profile = SmoothedPulse(angle, 0.3 / T, 0.05 / T)
        exact = simulate(BEAM, profile, 0.4 / T, grid_points=6, time_step=h, effects=ON)
        linear = simulate(BEAM, profile, 0.4 / T, grid_points=6, time_step=h, effects=LINEAR)
        assert isinstance(exact.model, LargeDeflectionModel)
        peak = np.max(np.abs(linear.tip_deflection))
        gaps.append(np.max(np.abs(exact.tip_deflection - linear.tip_deflection)) / peak)
        torque_gap = np.nanmax(np.abs(exact.hub_torque - linear.hub_torque))
        gaps[-1] = max(gaps[-1], torque_gap / np.nanmax(np.abs(linear.hub_torque)))
    assert gaps[0] > 1e-3          # the large-deflection terms are there at all
    for big, small in zip(gaps[:2], gaps[1:3]):
        assert 70 < big / small < 130, gaps          # amplitude^2
    assert gaps[-1] < 1e-10, gaps                    # down to rounding


def test_free_beam_keeps_its_energy_to_fourth_order():
    # released from a 10 % tip deflection, hub held at rest: no work is done on it
    drifts = []
    for k in (1, 2):
        model = LargeDeflectionModel.build(BEAM, 8, 2.0 / k, effects=ON)
        state = bent(model, 0.1)
        e0 = model.energy(state)
        energies = []
        for _ in range(200 * k):
            model.step_angle(state, 0.0)
            energies.append(model.energy(state))
        drifts.append(np.max(np.abs(np.array(energies) - e0)) / e0)
    assert drifts[0] < 1e-6, drifts
    assert drifts[0] / drifts[1] > 10.0, drifts      # fourth order: 16 expected


def test_time_error_is_fourth_order_on_a_spinning_beam():
    # released from 10 % at a held spin, against the same grid at a tiny step
    rate = 2.0 * T            # 2 rad/s
    end = 40.0

    def tip_at_end(h):
        model = LargeDeflectionModel.build(BEAM, 6, h, effects=ON)
        state = bent(model, 0.1, rate)
        state.theta_prev = -rate * h
        for _ in range(int(round(end / h))):
            model.step_angle(state, state.theta + rate * h)
        return model.tip_deflection(state)

    reference = tip_at_end(end / 640)
    errors = [abs(tip_at_end(end / m) - reference) for m in (20, 40)]
    order = math.log2(errors[0] / errors[1])
    assert order > 3.6, (errors, order)


def test_static_tip_is_the_elastica():
    # K q = P dY_tip/dq: the model's kinematics and strain energy, at a dead tip load
    load = 1.0                  # P L^2 / EI: a tip deflection of 30 %
    x, y, alpha = oracles.elastica_tip(load)
    errors = []
    for elements in (4, 8):
        model = LargeDeflectionModel.build(BEAM, elements, 1.0, effects=ON)
        stiffness = model.linear.stiffness.to_dense()
        state = model.initial_state()

        def tip(q):
            state.v = q
            return model.tip_position(state)
        q = np.zeros(model.unknowns)
        for _ in range(150):
            gradient = np.array([(tip(q + e * 1e-6)[1] - tip(q - e * 1e-6)[1]) / 2e-6
                                 for e in np.eye(len(q))])
            q_next = np.linalg.solve(stiffness, load * BEAM.slenderness * gradient)
            done = np.max(np.abs(q_next - q)) < 1e-11
            q = q_next
            if done:
                break
        position = tip(q)
        errors.append(max(abs(position[0] - BEAM.hub_radius - x), abs(position[1] - y)))
        assert model.tip_deflection(state) == position[1]
    assert errors[1] < 5e-8, errors
    assert errors[0] / errors[1] > 12.0, errors      # h^4


def test_off_by_default_and_never_a_product():
    assert not Effects().large_deflection
    assert not effects_from_mapping({}, None, 'scene.yaml').large_deflection
    model = compile_model(BEAM, 6, 1.0, effects=ON)
    assert isinstance(model, LargeDeflectionModel) and not takes_products(model)
    assert isinstance(compile_model(BEAM, 6, 1.0, effects=LINEAR), HermiteModel)
    assert takes_products(compile_model(BEAM, 6, 1.0, effects=LINEAR))


@pytest.mark.parametrize('method', ['thesis', 'fd-staggered', 'fd-ghost', 'hermite-exact'])
def test_methods_without_it_refuse_it(method):
    with pytest.raises(ValueError, match=f"method '{method}' does not take "
                                         'effects.large_deflection'):
        compile_model(BEAM, 6, 1.0, method, ON)


@pytest.mark.parametrize('section, reason', [
    ({'large_deflection': True}, 'set effects.centrifugal_stiffening: true'),
    ({'large_deflection': True, 'centrifugal_stiffening': True, 'extension': True},
     'inextensible'),
    ({'large_deflection': True, 'centrifugal_stiffening': True, 'rotary_inertia': True,
      'rotary_inertia_form': 'thesis'}, 'only effects.rotary_inertia_form: consistent'),
])
def test_scene_refuses_what_it_does_not_model(section, reason):
    with pytest.raises(ParameterError, match=reason):
        effects_from_mapping(section, None, 'scene.yaml')


def test_torque_drive_keeps_energy_and_momentum():
    # a free hub, no torque, released from 10 %: momentum and energy are the arm's own
    model = LargeDeflectionModel.build(BEAM, 6, 1.0, effects=ON)
    state = bent(model, 0.1)
    e0 = model.energy(state)
    m0 = model.momentum(state.v, state.v_rate, state.rate)
    for _ in range(300):
        model.step_torque(state, 0.0)
    assert abs(model.momentum(state.v, state.v_rate, state.rate) - m0) < 1e-10
    assert abs(model.energy(state) - e0) / e0 < 1e-6
    assert state.rate != 0.0 and state.theta != 0.0     # the hub did turn


def test_the_simulator_runs_it_step_by_step():
    # a long held rate: the linear model's engine takes products, this one never
    from flexbeam_sim import Simulator
    runs = {}
    for scene in ('scenes/large_deflection.yaml', 'scenes/fast_spin.yaml'):
        sim = Simulator(scene=scene, publish_rate=10.0, grid_points=6)
        sim.reset()
        sim.step(velocity=0.3)
        for _ in range(3):
            obs = sim.step()
        runs[scene] = (sim.engine.linear_steps, obs.tip_deflection)
        assert type(sim.engine.plant.model).__name__ == (
            'LargeDeflectionModel' if 'large' in scene else 'HermiteModel')
    assert runs['scenes/large_deflection.yaml'][0] == 0
    assert runs['scenes/fast_spin.yaml'][0] > 0
    large, linear = runs['scenes/large_deflection.yaml'][1], runs['scenes/fast_spin.yaml'][1]
    assert large != linear and abs(large - linear) < 0.05 * abs(linear)


def test_the_accuracy_target_takes_a_large_deflection_scene():
    # its frequencies are its linearisation's; no linear model-form error is claimed
    from flexbeam_sim.model.scene import load_scene
    from flexbeam_sim.paths import config_dir
    from flexbeam_sim.planning import accuracy
    scene = load_scene(config_dir() / 'scenes' / 'large_deflection.yaml')
    choice = accuracy.choose(0.01, scene, 1.0, ('hermite', 'fd-staggered'))
    assert choice.method == 'hermite' and choice.model_form_error == 0.0


def test_a_scene_refuses_hub_friction_with_it(tmp_path):
    from flexbeam_sim.model.scene import load_scene
    from flexbeam_sim.paths import config_dir
    text = (config_dir() / 'scenes' / 'large_deflection.yaml').read_text().replace(
        '../beam_thesis.yaml', str(config_dir() / 'beam_thesis.yaml'))
    path = tmp_path / 'scene.yaml'
    path.write_text(text + 'hub_friction: {viscous: 0.0, coulomb: 0.01, breakaway: 0.02}\n')
    with pytest.raises(ParameterError, match='hub_friction with effects.large_deflection'):
        load_scene(path)


def test_a_step_at_rest_evaluates_nothing(monkeypatch):
    # an idle node steps a straight beam at rest: the equilibrium, without the kinematics
    model = LargeDeflectionModel.build(BEAM, 6, 1.0, effects=ON)
    state = model.initial_state()
    calls = []
    original = LargeDeflectionModel._inertial
    monkeypatch.setattr(LargeDeflectionModel, '_inertial',
                        lambda *a, **k: calls.append(1) or original(*a, **k))
    for _ in range(5):
        assert model.step_angle(state, 0.0) == 0.0
    assert calls == [] and not state.v.any() and state.step == 5
    model.step_angle(state, 1e-3)
    assert calls and state.v.any()
