"""
Identification on recordings it did not make: the shipped scenes with parameters changed.

Each recording is made here by the simulator (test/identify_recordings.py)
from a *true* arm, the shipped scene with its parameters changed by 10 to
30 %, with the scene's sensor noise; the fit starts from the shipped scene
and must find the true values within the intervals it reports, and the
first natural frequency within 0.1 %.  The refusals: a recording cut
short, one that lost messages, one whose signal is too small, one of
another arm, each with the reason.
"""
from dataclasses import replace
import math
import os
from pathlib import Path
from types import SimpleNamespace

from flexbeam_sim.bag.signals import read_recording
from flexbeam_sim.bag.simulated import LAB_GRID_POINTS
from flexbeam_sim.bag.simulated import LAB_MOTOR
from flexbeam_sim.bag.simulated import lab_motor_arms
from flexbeam_sim.bag.simulated import lab_motor_ramps
from flexbeam_sim.bag.simulated import QUANSER
from flexbeam_sim.bag.simulated import quanser_truth
from flexbeam_sim.bag.simulated import record
from flexbeam_sim.bag.simulated import smooth_move
from flexbeam_sim.identify.fit import identify
from flexbeam_sim.identify.fit import Options
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.sensors import Noise
from flexbeam_sim.tools.executor import LocalPool
from flexbeam_sim.tools.identify import identify_files
import pytest

NOISY = 'scenes/noisy_sensors.yaml'


def true_arm(start):
    """Give the arm the recording is made of: the start scene changed by 10 to 30 %."""
    beam = replace(start.beam, youngs_modulus=start.beam.youngs_modulus * 1.2,
                   density=start.beam.density * 0.85, hub_inertia=start.beam.hub_inertia * 1.25)
    scene = replace(start, beam=beam)
    if scene.sensors is not None:
        sensors = replace(scene.sensors, tip_deflection=Noise(1e-4, 8e-5),
                          hub_rate=Noise(0.004, 0.0024))
        scene = replace(scene, sensors=sensors, seed=11)
    return scene


def first_frequency(scene, grid_points=12):
    plant = Plant(replace(scene, sensors=None), grid_points, 1e-3)
    return float(plant.model.modes(1)[0][0]) / scene.beam.time_scale / (2 * math.pi)


TRUE_VALUES = {
    'youngs_modulus': lambda s: s.beam.youngs_modulus, 'density': lambda s: s.beam.density,
    'hub_inertia': lambda s: s.beam.hub_inertia,
    'tip_bias': lambda s: s.sensors.tip_deflection.bias,
    'rate_bias': lambda s: s.sensors.hub_rate.bias,
    # the encoder reports whole counts (floor): on average half a count low
    'angle_offset': lambda s: -math.pi / s.sensors.counts_per_revolution,
}


def _fit(case):
    """
    Make one case's recording in `folder` and fit it (in a worker process): what is checked.

    The recording and the fit are those the case's test checks; the result
    comes back by pickle, so only the plain parts of it (the recording's ROS
    messages stay here).
    """
    name, folder = case[0], Path(case[1])
    if name == 'noisy':
        start = load_scene(NOISY)
        path = record(folder / 'noisy.mcap', true_arm(start),
                      [('trajectory', 0.1, smooth_move(0.05, 0.8))], 3.5)
        result = identify_files([path], start, folder / 'fitted.yaml')
    elif name == 'lab':
        # velocity ramps through the PI loop tuned on the rigid inertia, with stick-slip
        # friction; a coarse grid and a short recording (the fit runs the recording's grid)
        start, truth = lab_motor_arms()
        path = record(folder / 'lab.mcap', truth, lab_motor_ramps(), 3.0, scene_name=LAB_MOTOR,
                      grid_points=LAB_GRID_POINTS)
        result = identify([read_recording(path)], start, Options(fit_delay=False))
    else:
        path = record(folder / 'rotflex.mcap', quanser_truth(), [
            ('torque', 0.1, 0.05), ('torque', 0.25, -0.05), ('torque', 0.4, 0.0)], 2.5,
            scene_name=QUANSER)
        result = identify([read_recording(path)], load_scene(QUANSER))
    return SimpleNamespace(estimates=result.estimates, frequencies=result.frequencies,
                           delay_interval=result.delay_interval, beam=result.scene.beam,
                           out=folder / 'fitted.yaml')


# the test of each fit _fit makes
FITTED = {'noisy': 'test_noisy_sensors_arm_is_recovered_within_its_intervals',
          'lab': 'test_lab_motor_arm_is_recovered_within_its_intervals',
          'quanser': 'test_the_quanser_arm_is_recovered_from_a_torque_maneuver'}


@pytest.fixture(scope='module')
def fits(request, tmp_path_factory):
    # Each fit keeps one core busy for tens of seconds and needs nothing of the
    # others: the fits of the tests selected run at once, in worker processes.
    selected = {getattr(item, 'originalname', item.name) for item in request.session.items}
    names = [name for name, test in FITTED.items() if test in selected]
    cases = [(name, str(tmp_path_factory.mktemp(name))) for name in names]
    return dict(zip(names, LocalPool(min(len(cases), os.cpu_count() or 1)).map(_fit, cases)))


@pytest.mark.slow
def test_noisy_sensors_arm_is_recovered_within_its_intervals(fits):
    start = load_scene(NOISY)
    truth, result = true_arm(start), fits['noisy']
    out = result.out
    assert load_scene(out).beam == result.beam
    assert out.with_suffix('.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'not identified' not in out.with_suffix('.md').read_text()
    checked = []
    for e in result.estimates:
        assert e.identified, f'{e.name}: {e.note}'
        low, high = e.interval
        true = TRUE_VALUES[e.name](truth)
        assert low <= true <= high, f'{e.name}: true {true:g} outside [{low:g}, {high:g}]'
        checked.append(e.name)
    assert {'youngs_modulus', 'density', 'hub_inertia'} <= set(checked)
    assert result.frequencies['fitted'] == pytest.approx(first_frequency(truth), rel=1e-3)
    assert result.frequencies['start'] == pytest.approx(first_frequency(start), rel=1e-3)
    # the start was really off: the frequency moved by far more than the tolerance
    assert abs(result.frequencies['start'] / result.frequencies['fitted'] - 1) > 0.1
    # the delay the sensors have: 3 steps inside the range the data cannot tell apart
    low, high = result.delay_interval
    assert low <= truth.sensors.delay_steps <= high


def test_a_recording_cut_short_is_refused(tmp_path):
    start = load_scene(NOISY)
    path = record(tmp_path / 'short.mcap', true_arm(start),
                  [('trajectory', 0.1, smooth_move(0.05, 0.8))], 1.6)
    with pytest.raises(IdentifyError, match='ends .* after the maneuver.*cut short'):
        identify([read_recording(path)], start)


def test_a_recording_that_lost_messages_is_refused(tmp_path):
    start = load_scene(NOISY)
    path = record(tmp_path / 'lossy.mcap', true_arm(start),
                  [('trajectory', 0.1, smooth_move(0.05, 0.8))], 3.5, drop_every=10)
    with pytest.raises(IdentifyError, match=r'messages on /tip/deflection are missing.*lost'):
        identify([read_recording(path)], start)


def test_a_signal_too_small_is_refused(tmp_path):
    start = load_scene(NOISY)
    path = record(tmp_path / 'small.mcap', true_arm(start),
                  [('trajectory', 0.1, smooth_move(0.0002, 0.8))], 3.5)
    with pytest.raises(IdentifyError, match='too small'):
        identify([read_recording(path)], start)


def test_a_recording_of_another_arm_is_refused(tmp_path):
    start = load_scene(NOISY)
    arm = true_arm(start)
    other = replace(arm, effects=replace(arm.effects, payload_mass=0.05, payload_inertia=2e-6))
    path = record(tmp_path / 'other.mcap', other,
                  [('trajectory', 0.1, smooth_move(0.03, 0.8))], 8.0)
    with pytest.raises(IdentifyError, match='another arm'):
        identify([read_recording(path)], start, Options(max_change=0.3))


LAB_VALUES = dict(TRUE_VALUES, friction_viscous=lambda s: s.hub_friction.viscous,
                  friction_coulomb=lambda s: s.hub_friction.coulomb)


@pytest.mark.slow
def test_lab_motor_arm_is_recovered_within_its_intervals(fits):
    truth, result = lab_motor_arms()[1], fits['lab']
    values = LAB_VALUES
    names = []
    for e in result.estimates:
        # the hub torque is recorded: every parameter is identified
        assert e.identified, f'{e.name}: {e.note}'
        low, high = e.interval
        true = values[e.name](truth)
        assert low <= true <= high, f'{e.name}: true {true:g} outside [{low:g}, {high:g}]'
        names.append(e.name)
    assert {'youngs_modulus', 'density', 'hub_inertia', 'friction_viscous',
            'friction_coulomb'} <= set(names)
    assert result.frequencies['fitted'] == pytest.approx(
        first_frequency(truth, LAB_GRID_POINTS), rel=1e-3)


@pytest.mark.slow
def test_the_quanser_arm_is_recovered_from_a_torque_maneuver(fits):
    truth, result = quanser_truth(), fits['quanser']
    values = dict(TRUE_VALUES, friction_viscous=lambda s: s.hub_friction.viscous)
    for e in result.estimates:
        assert e.identified, f'{e.name}: {e.note}'
        low, high = e.interval
        true = values[e.name](truth)
        assert low <= true <= high, f'{e.name}: true {true:g} outside [{low:g}, {high:g}]'
    assert result.frequencies['fitted'] == pytest.approx(first_frequency(truth), rel=1e-3)
