"""
The `sim` node with a real arm's effects: measured and true outputs, recorded and resimulated.

Real rclpy/DDS and real MCAP files read back by rosbags and by the bag reader.
"""
import math

from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.nodes import replay_node
import numpy as np
from oracles import encoder_reading
from ros_harness import SimHarness
from ros_harness import wait_for
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64


def _record(path, scene, until=0.6):
    sim = SimHarness(record=str(path), scene=scene, publish_rate=200.0)
    try:
        sim.cmd_velocity.publish(Float64(data=0.3))
        sim.wait_commands(accepted=1)
        sim.run_until(until)
        wait_for(lambda: len(sim.tips) >= int(until * 200) - 1, what='tip messages')
        return sim.ns, list(sim.tips)
    finally:
        sim.close()


def _series(path, ns):
    with AnyReader([path]) as reader:
        rows = {}
        for c, t, raw in reader.messages():
            rows.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
    return rows


def test_noisy_sensors_publish_measurement_and_truth_and_resimulate_exactly(tmp_path):
    path = tmp_path / 'noisy.mcap'
    ns, live_tips = _record(path, 'scenes/noisy_sensors.yaml')
    rows = _series(path, ns)
    measured = np.array([m.data for _, m in rows[f'{ns}/tip/deflection']])
    truth = np.array([m.data for _, m in rows[f'{ns}/truth/tip/deflection']])
    assert list(measured) == live_tips                       # what subscribers received
    assert len(measured) == len(truth) > 100
    error = measured - truth
    assert np.std(error) > 3e-5 and abs(np.mean(error)) < 1e-3   # noisy, about its bias
    angles = np.array([m.position[0] for _, m in rows[f'{ns}/joint_states']])
    true_angles = np.array([m.position[0] for _, m in rows[f'{ns}/truth/joint_states']])
    assert np.allclose(angles, encoder_reading(angles + 1e-12, 4096))   # whole counts
    assert not np.array_equal(angles, true_angles)
    # held at the 50 Hz sensor rate: runs of equal values at the 200 Hz publish rate
    assert len(np.unique(measured)) < 0.4 * len(measured)
    result = replay_node.resimulate(open_bag(path))
    assert not result.problems, result.problems
    assert result.largest == 0.0, result.report()      # the seeded noise is resimulated
    assert result.outputs == 5 * len(measured)


def test_an_ideal_scene_publishes_no_truth_topics(tmp_path):
    path = tmp_path / 'ideal.mcap'
    ns, _ = _record(path, 'scenes/thesis.yaml', until=0.2)
    bag = open_bag(path)
    assert bag.contents.topics[f'{ns}/truth/tip/deflection'].message_count == 0
    assert bag.contents.topics[f'{ns}/tip/deflection'].message_count > 30


def test_lab_motor_reports_the_friction_and_limit_in_the_hub_torque(make_sim):
    # the default method: hub friction is solved with hermite's hub step
    sim = make_sim(scene='scenes/lab_motor.yaml', publish_rate=200.0)
    sim.cmd_velocity.publish(Float64(data=0.3))
    sim.wait_commands(accepted=1)
    sim.run_until(2.0)
    torques = np.array(sim.torques)
    assert np.max(np.abs(torques)) <= 0.15 + 1e-12        # actuator.torque_limit
    rate = sim.joint_states[-1].velocity[0]
    assert math.isclose(rate, 0.3, rel_tol=0.1)
    # cruising, the motor carries at least the Coulomb friction
    assert np.mean(torques[-40:]) > 0.006


def test_a_time_step_too_long_for_the_sensors_is_refused_and_changes_nothing(make_sim):
    sim = make_sim(scene='scenes/noisy_sensors.yaml')
    (result,) = sim.set_params(time_step=0.05)
    assert not result.successful
    assert 'sensors.rate' in result.reason and 'noisy_sensors.yaml' in result.reason
    assert sim.node.engine.plant.time_step == 1e-3
