"""Commands a careless or hostile peer sends: refused with a bounded reason, state untouched."""
import math

from builtin_interfaces.msg import Duration
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import MAX_START_AHEAD
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

DEFAULT_LIMITS = Limits(max_velocity=10.0, max_torque=10.0)   # explicit: the old node defaults


def engine(scene='scenes/thesis.yaml', limits=DEFAULT_LIMITS):
    return Engine(Plant(load_scene(scene), 20, 1e-3), limits)


def trajectory(times, velocities, joints=('hub',)):
    msg = JointTrajectory(joint_names=list(joints))
    for t, v in zip(times, velocities):
        msg.points.append(JointTrajectoryPoint(
            positions=[0.0] * len(joints), velocities=[float(v)] * len(joints),
            time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)) % 10**9)))
    return msg


def refusal(e, kind, value, stamp_ns=0) -> str:
    before = (e.plant.state.theta, e.drive.mode, e.accepted)
    with pytest.raises(CommandRefused) as err:
        e.command(kind, value, stamp_ns)
    assert (e.plant.state.theta, e.drive.mode, e.accepted) == before
    return str(err.value)


def test_a_long_trajectory_with_a_nan_is_refused_in_a_few_words():
    velocities = [0.1] * 9_999 + [0.0]
    velocities[53] = math.nan
    msg = trajectory([i * 1e-3 for i in range(10_000)], velocities)
    text = refusal(engine(), 'trajectory', msg)
    assert 'velocities at point #53 are not finite' in text
    assert len(text) < 200


def test_duplicate_joint_names_are_refused():
    msg = trajectory([0.0, 1.0], [0.1, 0.0], joints=('hub', 'hub'))
    assert "don't match the controller joints (hub; got 2 joint names)" in refusal(
        engine(), 'trajectory', msg)


def test_many_joint_names_are_not_echoed():
    msg = trajectory([0.0, 1.0], [0.1, 0.0], joints=[f'j{i}' * 30 for i in range(10_000)])
    text = refusal(engine(), 'trajectory', msg)
    assert 'got 10000 joint names' in text and len(text) < 400


def test_a_trajectory_stamped_years_ahead_is_refused():
    e = engine()
    years = int(11 * 365.25 * 86400 * 1e9)
    text = refusal(e, 'trajectory', trajectory([0.0, 1.0], [0.0, 0.0]), stamp_ns=years)
    assert f'more than {MAX_START_AHEAD:g} s' in text


def test_the_first_natural_frequency_is_the_critical_rate():
    e = engine()
    first = e.physics.critical_rate
    assert first == pytest.approx(7.58, abs=0.05)      # the thesis beam, in rad/s
    with pytest.raises(CommandRefused, match='first natural frequency'):
        e.physics.check_velocity(0.5 * (first + 10.0))
    e.physics.check_velocity(0.9 * first)
    assert engine('scenes/fast_spin.yaml').physics.critical_rate == math.inf


@pytest.mark.parametrize('scene', ['scenes/thesis.yaml', 'scenes/payload.yaml'])
def test_the_torque_bound_is_where_the_model_faults(scene):
    e = engine(scene)
    bound = e.physics.step_torque
    assert bound < DEFAULT_LIMITS.max_torque
    with pytest.raises(CommandRefused, match='validity of the linear model'):
        e.physics.check_torque(1.2 * bound)
    for factor, faults in ((0.9, False), (1.1, True)):
        plant = Plant(load_scene(scene), 20, 1e-3)
        fault = None
        for _ in range(1500):
            plant.step_torque(factor * bound)
            fault = plant.validity()
            if fault:
                break
        assert (fault is not None) == faults, (factor, fault)
