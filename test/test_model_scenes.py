"""
Scenes: each effect against an independent oracle, and the refusals.

Each effect is checked against an oracle that does not come from the code
under test (test/oracles.py); every conservative combination against the
power balance in test_model_effects.py, over every method.
"""
import dataclasses
import math
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np
import oracles
import pytest

SCENES = Path(__file__).resolve().parent.parent / 'config' / 'scenes'
THESIS = load_scene(SCENES / 'thesis.yaml')
BEAM = THESIS.beam.nondimensional()
SHIPPED = ('rigid', 'thesis', 'rayleigh', 'coupled', 'fast_spin', 'damped', 'payload',
           'large_deflection')
EXPECTED_EFFECTS = {'rigid': {'rigid'}, 'thesis': set(), 'rayleigh': {'rotary_inertia'},
                    'coupled': {'extension'}, 'fast_spin': {'centrifugal_stiffening'},
                    'damped': {'damping'}, 'payload': {'payload'},
                    'large_deflection': {'centrifugal_stiffening', 'large_deflection'}}


def test_every_shipped_scene_loads_and_says_what_it_simulates():
    for name in SHIPPED:
        scene = load_scene(SCENES / f'{name}.yaml')
        assert scene.name == name
        assert name.split('_')[0] in scene.describe() or name in ('thesis', 'coupled', 'damped')
        # describe() starts with the name: what matters is that each scene
        # switches on exactly the effect it is named for
        on = {e for e in ('rotary_inertia', 'extension', 'centrifugal_stiffening',
                          'large_deflection') if getattr(scene.effects, e)}
        on |= {'rigid'} if not scene.effects.flexure else set()
        on |= {'damping'} if scene.effects.damping_ratio else set()
        on |= {'payload'} if scene.effects.payload_mass else set()
        assert on == EXPECTED_EFFECTS[name], (name, on)
        assert scene.drive == ('torque' if name == 'payload' else 'velocity')


def test_effects_that_are_off_cost_nothing_in_the_model():
    rigid = Plant(load_scene(SCENES / 'rigid.yaml'), 20, 1e-3)
    assert rigid.model.unknowns == 0 and not hasattr(rigid.state, 'v')
    thesis = Plant(THESIS, 20, 1e-3, 'fd-staggered')
    coupled = Plant(load_scene(SCENES / 'coupled.yaml'), 20, 1e-3, 'fd-staggered')
    assert thesis.model.mass.n == thesis.model.grid.size          # no axial unknowns
    assert coupled.model.mass.n == coupled.model.grid.size + 20   # N axial cells
    assert thesis.model.damping is None
    assert set(thesis.model.mass.diagonals) == {0}                # lumped: no rotary terms
    # without stiffening the step matrix is never refactored
    factor = thesis.state.factors
    for _ in range(50):
        thesis.step_velocity(0.3)
    assert thesis.state.factors is factor


def test_rigid_scene_torque_is_rigid_inertia_times_acceleration():
    scene = load_scene(SCENES / 'rigid.yaml')
    plant = Plant(scene, 20, 1e-3)
    nd = BEAM
    it = oracles.rigid_inertia(nd.hub_inertia, nd.hub_radius) * scene.beam.density * \
        scene.beam.area * scene.beam.length ** 3
    profile = SmoothedPulse(math.pi / 2, 2.0, 0.5)
    dt = plant.time_step
    for j in range(1, 2001):
        plant.step_angle(profile.angle(j * dt))
        # torque of step j-1: the second difference of the prescribed angle
        accel = ((profile.angle(j * dt) - 2 * profile.angle((j - 1) * dt)
                  + profile.angle(max(j - 2, 0) * dt)) / dt ** 2
                 if j > 1 else profile.angle(dt) / dt ** 2)
        assert plant.hub_torque == pytest.approx(it * accel, rel=1e-12, abs=1e-15)
    free = Plant(scene, 20, 1e-3)
    for _ in range(1000):
        free.step_torque(0.02)
    # the central difference's exact answer, and 1/2 tau t^2 / It to O(dt)
    assert free.hub_angle == pytest.approx(0.02 / it * 1e-6 * 1000 * 1001 / 2, rel=1e-10)
    assert free.hub_angle == pytest.approx(0.5 * 0.02 / it * 1.0 ** 2, rel=2e-3)


def _frequencies(effects, count, slenderness=None, n=80):
    beam = BEAM if slenderness is None else dataclasses.replace(BEAM, slenderness=slenderness)
    model = methods.compile_model(beam, n, 1.0, 'fd-staggered', effects)
    return methods.fd_modes(model, count)[0]


def test_rayleigh_frequencies_match_the_rayleigh_cantilever():
    s = 1e-3         # a stubby beam, so rotary inertia matters (0.5 % on mode 3)
    rayleigh = _frequencies(Effects(rotary_inertia=True), 3, s)
    bernoulli = _frequencies(Effects(), 3, s)
    exact = np.asarray(oracles.rayleigh_cantilever_frequencies(s, 3))
    exact_be = np.asarray(oracles.cantilever_beta(3)) ** 2 * math.sqrt(s)
    # the rotary-inertia shift is reproduced, beyond the grid's own error
    shift = rayleigh / bernoulli - 1
    exact_shift = exact / exact_be - 1
    assert np.abs(shift - exact_shift).max() < 0.05 * np.abs(exact_shift).max()
    assert np.abs(rayleigh / exact - 1).max() < 3e-3


PAYLOAD = load_scene(SCENES / 'payload.yaml').compiled_effects()


@pytest.mark.parametrize('mu,j,tolerance', [
    (1.0, 0.0, 5e-3),
    (PAYLOAD.payload_mass, PAYLOAD.payload_inertia, 5e-3),    # the shipped payload
    # a body as big as the beam: the published end rows build v'' = 0 into
    # the stencil, while its rotary inertia needs I* v''(1) = j w^2 v'(1),
    # an O(dx) error seen in modes 2-3
    (1.5, 0.05, 3.5e-2),
])
def test_tip_mass_frequencies_match_the_cantilever_with_a_tip_body(mu, j, tolerance):
    fd = _frequencies(Effects(payload_mass=mu, payload_inertia=j), 3)
    exact = np.asarray(oracles.tip_mass_cantilever_frequencies(BEAM.slenderness, mu, j, 3))
    assert abs(fd[0] / exact[0] - 1) < 5e-3
    assert np.abs(fd / exact - 1).max() < tolerance


@pytest.mark.parametrize('spin_ratio', [1.0, 2.0, 4.0, 6.0])
def test_stiffened_in_plane_frequency_rises_as_in_the_published_table(spin_ratio):
    """Wright et al. 1982 flapwise table (hub radius 0); in-plane w^2 = w_flap^2 - spin^2."""
    beam = dataclasses.replace(BEAM, hub_radius=0.0)
    model = methods.compile_model(beam, 40, 1.0, 'fd-staggered',
                                  Effects(centrifugal_stiffening=True))
    scale = math.sqrt(beam.slenderness)          # sqrt(EI / (m L^4)) in these units
    spin = spin_ratio * scale
    flap = oracles.rotating_cantilever_flapwise([spin_ratio])[0]
    in_plane = math.sqrt(flap ** 2 - spin_ratio ** 2) * scale
    fd = methods.fd_modes(model, 1, spin=spin)[0][0]
    assert fd == pytest.approx(in_plane, rel=3e-3)


def test_stiffened_frequency_with_the_thesis_hub_matches_the_series_solution():
    model = methods.compile_model(BEAM, 40, 1.0, 'fd-staggered',
                                  Effects(centrifugal_stiffening=True))
    w1 = oracles.cantilever_beta(1)[0] ** 2 * math.sqrt(BEAM.slenderness)
    for ratio in (0.5, 1.5):
        exact = oracles.rotating_cantilever_frequencies(BEAM.slenderness, ratio * w1,
                                                        BEAM.hub_radius, 1, in_plane=True)[0]
        assert methods.fd_modes(model, 1, spin=ratio * w1)[0][0] == pytest.approx(exact, rel=3e-3)


def _spin_amplitude(effects, ratio, periods=8):
    w1 = oracles.cantilever_beta(1)[0] ** 2 * math.sqrt(BEAM.slenderness)
    dt = 2 * math.pi / w1 / 100
    model = methods.compile_model(BEAM, 20, dt, 'fd-staggered', effects)
    state = model.initial_state()
    _, shapes = methods.fd_modes(model, 1)
    state.v = 1e-5 * shapes[:, 0]
    state.v_prev = state.v.copy()
    rate = ratio * w1
    state.theta_prev = -rate * dt
    peak = []
    for j in range(100 * periods):
        model.step_angle(state, state.theta + rate * dt)
        peak.append(abs(model.tip_deflection(state)))
    return np.array(peak)


def test_spin_above_the_first_frequency_stays_bounded_only_with_stiffening():
    stiffened = _spin_amplitude(Effects(centrifugal_stiffening=True), 1.3)
    soft = _spin_amplitude(Effects(), 1.3)
    assert stiffened.max() < 3 * stiffened[:100].max()
    assert soft[-1] > 1e3 * soft[:100].max()


def test_extension_static_stretch_under_steady_spin_matches_the_closed_form():
    scene = load_scene(SCENES / 'coupled.yaml')
    plant = Plant(scene, 40, 1e-3)
    rate = 0.5 * 7.575      # rad/s, half the first natural frequency
    # a slow spin-up (rising edge only) leaves the bending at rest, whose
    # Coriolis force would otherwise stretch the beam too
    ramp = SmoothedPulse(1.0, 100.0, 10.0)
    stretch = []
    for j in range(1, 12001):
        plant.step_velocity(rate * ramp.velocity(j * 1e-3) / ramp.rate)
        if j > 10000:
            stretch.append(plant.tip_extension)
    spin = rate * scene.beam.time_scale
    exact = oracles.static_axial_stretch(spin, BEAM.hub_radius, 1.0) * scene.beam.length
    assert np.mean(stretch) == pytest.approx(exact, rel=3e-3)


def test_damping_decays_free_vibration_at_the_rate_set():
    scene = load_scene(SCENES / 'damped.yaml')
    plant = Plant(scene, 20, 1e-3)
    model = plant.model
    _, shapes = methods.fd_modes(model, 1)
    coarse = methods.compile_model(BEAM, 20, model.time_step, 'fd-staggered')
    w1 = methods.fd_modes(coarse, 1)[0][0]
    plant.state.v = 1e-3 * shapes[:, 0]
    plant.state.v_prev = plant.state.v.copy()
    amplitude = []
    for _ in range(5000):
        plant.step_velocity(0.0)
        if _ % 50 == 0:
            amplitude.append(methods.fd_residual_amplitudes(model, plant.state, 1)[0])
    t = np.arange(len(amplitude)) * 50 * model.time_step
    decay = -np.polyfit(t, np.log(amplitude), 1)[0]
    sigma, _ = oracles.kelvin_voigt_decay(model.effects.damping, w1)
    assert decay == pytest.approx(scene.effects.damping_ratio * w1, rel=1e-2)
    assert decay == pytest.approx(sigma, rel=1e-2)


def _write(tmp_path, text):
    path = tmp_path / 'scene.yaml'
    path.write_text(f"beam_file: {SCENES.parent / 'beam_thesis.yaml'}\n" + text)
    return path


@pytest.mark.parametrize('text,named', [
    ('effects:\n  flexure: true\n  warp_drive: true\n', 'effects.warp_drive'),
    ('effects:\n  rotary_inertia: maybe\n', 'effects.rotary_inertia'),
    ('effects:\n  damping_ratio: 1.5\n', 'effects.damping_ratio'),
    ('effects:\n  damping_ratio: .nan\n', 'effects.damping_ratio'),
    ('payload:\n  inertia: 1.0e-6\n', 'payload.mass'),
    ('payload:\n  mass: -1\n', 'payload.mass'),
    ('drive: thrust\n', 'drive'),
    ('effects:\n  flexure: false\n  rotary_inertia: true\n', 'effects.rotary_inertia'),
    ('effects:\n  extension: true\n  rotary_inertia: true\n', 'effects.extension'),
    ('colour: red\n', 'colour'),
])
def test_bad_scenes_are_refused_naming_the_field_and_the_file(tmp_path, text, named):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as err:
        load_scene(path)
    assert named in str(err.value) and str(path) in str(err.value)


def test_torque_driven_rigid_hub_with_no_inertia_is_refused(tmp_path):
    path = tmp_path / 'scene.yaml'
    beam = (SCENES.parent / 'beam_thesis.yaml').read_text().replace('inertia: 1.7628e-3',
                                                                    'inertia: 0.0')
    path.write_text(beam + 'drive: torque\neffects:\n  flexure: false\n')
    with pytest.raises(ParameterError, match='hub.inertia'):
        load_scene(path)


def test_missing_beam_file_is_named(tmp_path):
    path = tmp_path / 'scene.yaml'
    path.write_text('beam_file: nowhere.yaml\n')
    with pytest.raises(ParameterError, match='nowhere.yaml'):
        load_scene(path)


def test_planner_cancels_the_mode_of_the_stiffened_model():
    """
    Check that the planner cancels the first mode of the stiffened model.

    A simple-flexure te used on a stiffened beam leaves a first-mode
    residual thousands of times larger than the te planned for that model.
    """
    from flexbeam_sim.model.effects import SIMPLE_FLEXURE
    from flexbeam_sim.model.maneuvers import rectangular_pulse
    from flexbeam_sim.planning import planner
    scene = load_scene(SCENES / 'fast_spin.yaml')
    stiff = scene.compiled_effects()
    ts = scene.beam.time_scale
    residual = {}
    for label, effects in (('stiffened', stiff), ('simple', SIMPLE_FLEXURE)):
        model = planner.PlanningModel(scene.beam, 20, 'fd-staggered', 1e-3, effects)
        te = planner.cancelling_pulse_time(model, math.pi / 2, 1, 6) / ts
        sol = methods.simulate(BEAM, rectangular_pulse(math.pi / 2 / te, te), 1.1 * te,
                               'fd-staggered', grid_points=20, time_step=1e-3 / ts,
                               residual_modes=1, effects=stiff)
        residual[label] = sol.residual[0]
    assert residual['simple'] > 1000 * residual['stiffened']


def _refactors(plant, rates):
    count, current = 0, plant.state.factors
    for rate in rates:
        plant.step_velocity(rate)
        if plant.state.factors is not current:
            count, current = count + 1, plant.state.factors
    return count


def test_stiffening_refactors_only_when_the_spin_moves():
    pulse = [0.315 if j < 2000 else 0.0 for j in range(3000)]
    scene_file = SCENES / 'fast_spin.yaml'
    assert _refactors(Plant(load_scene(scene_file), 20, 1e-3, 'fd-staggered'), pulse) == 2
    rocking = [1e-4 * math.sin(j / 50) for j in range(2000)]      # a hub rocking about rest
    assert _refactors(Plant(load_scene(scene_file), 20, 1e-3, 'fd-staggered'), rocking) == 0


@pytest.mark.parametrize('offset', [0.0, 0.37, 0.81])
def test_a_held_spin_runs_with_the_matrix_of_that_spin_whatever_the_alignment(offset):
    # issue 10: spin up smoothly to mu = 50 on a hub of radius 0, hold, read
    # the in-plane frequency off the tip; the trajectory's knots fall
    # differently against the steps for each offset
    from flexbeam_sim.sim.spin_hold import spin_up_and_hold
    result = spin_up_and_hold(50.0, 20, 2e-3, spin_up=8.0, hold=5.0, offset=offset)
    assert result.factored_spin2 == pytest.approx(result.held_spin2, rel=1e-9)
    assert result.frequency == pytest.approx(result.model_frequency, rel=1e-5)
    # and that frequency is the grid's: within its O(dx^2) error of sqrt(flap^2 - mu^2)
    reference = math.sqrt(51.0805 ** 2 - 50.0 ** 2)
    assert 1.0 < result.frequency / reference < 1.25


def test_stiffening_refactors_against_the_net_stiffness_of_the_lowest_mode():
    # at mu = 50 the net in-plane stiffness is a small part of the spin's
    # terms: the matrix follows the spin closely enough that the explicit
    # remainder stays a small part of it
    from flexbeam_sim.sim.spin_hold import stiffened_scene
    from flexbeam_sim.sim.spin_hold import spin_unit
    scene = stiffened_scene()
    plant = Plant(scene, 20, 1e-3, 'fd-staggered')   # the FD's refactoring rule
    model = plant.model
    top = 50.0 / spin_unit(scene.beam) * scene.beam.time_scale
    worst = 0.0
    for j in range(1, 3001):
        rate = top * min(1.0, j / 2500)
        plant.step_velocity(rate / scene.beam.time_scale)
        spin2 = (plant.hub_rate * scene.beam.time_scale) ** 2
        net = (float(model.natural_frequencies(1, math.sqrt(spin2))[0]) ** 2
               if j % 100 == 0 else None)
        if net is not None:
            worst = max(worst, abs(spin2 - plant.state.factors.spin2) / net)
    assert worst <= 0.021
