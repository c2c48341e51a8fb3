"""
Reading recordings for identification: topic names, arms, and a recording with no commands.

The files are written here with the package's writer; a hub driven by its
measured angle (no commands recorded, as from a real arm) must bend the
beam as the commanded run did.
"""
from dataclasses import replace

from flexbeam_sim.bag.signals import read_recording
from flexbeam_sim.bag.signals import Topics
from flexbeam_sim.bag.simulated import record
from flexbeam_sim.bag.simulated import smooth_move
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.identify.fit import _prepare
from flexbeam_sim.identify.fit import Options
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.identify.simulate import Discretization
from flexbeam_sim.identify.simulate import simulate
from flexbeam_sim.model.scene import load_scene
import numpy as np
import pytest
from std_msgs.msg import Float64

MOVE = [('trajectory', 0.1, smooth_move(0.05, 0.8))]


def test_a_sim_recording_reads_with_its_commands_and_model_step(tmp_path):
    path = record(tmp_path / 'run.mcap', load_scene('scenes/noisy_sensors.yaml'), MOVE, 1.0)
    recording = read_recording(path)
    assert set(recording.signals) == {'hub_angle', 'hub_rate', 'hub_torque', 'tip'}
    assert recording.time_step == 1e-3 and recording.grid_points == 12
    assert [c.kind for c in recording.commands] == ['trajectory']
    assert recording.maneuver_end() == pytest.approx(0.9)
    assert recording.signals['tip'].t[0] == 0.0 and recording.signals['tip'].t.size == 101


def test_two_arms_in_one_file_need_the_namespace(tmp_path):
    path = tmp_path / 'two.mcap'
    with McapRecorder(path) as rec:
        for ns in ('/left', '/right'):
            rec.add_topic(f'{ns}/tip/deflection', Float64)
            rec.write(f'{ns}/tip/deflection', Float64(data=1.0 if ns == '/left' else 2.0), 1)
    with pytest.raises(IdentifyError, match='several arms.*namespace'):
        read_recording(path)
    assert read_recording(path, namespace='/right').signals['tip'].y.tolist() == [2.0]


def test_a_missing_tip_topic_names_the_topics_there(tmp_path):
    path = record(tmp_path / 'run.mcap', load_scene('scenes/thesis.yaml'), MOVE, 0.5)
    with pytest.raises(IdentifyError, match=r"no tip signal topic 'strain'.*joint_states"):
        read_recording(path, Topics(tip='strain'))


def test_without_commands_the_measured_hub_angle_drives_the_model(tmp_path):
    scene = load_scene('scenes/thesis.yaml')
    recording = read_recording(record(tmp_path / 'run.mcap', scene, MOVE, 2.0))
    bare = replace(recording, commands=[])
    prepared = _prepare(bare, Options(), warnings := [])
    assert 'measured angle' in warnings[0]
    assert 'hub_angle' not in prepared.compared and 'tip' in prepared.compared
    followed = simulate(scene, prepared.recording, Discretization(12, 1e-3), names=['tip'])
    measured = recording.signals['tip'].y
    error = np.max(np.abs(followed.values['tip'] - measured)) / np.max(np.abs(measured))
    assert error < 0.02
