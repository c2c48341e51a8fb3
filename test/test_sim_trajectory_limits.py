"""
Every drive under the same physical limits (issue 28, item 5), and a command's bounded cost.

A 6 rad/s velocity command is refused as a rate jump; the same jump sent as a
velocity-only or a positions-only trajectory, or as a JTC goal, must be
refused too (it faulted the model at once), while a trajectory that gets
there smoothly is taken and runs without a fault.
"""
import math

from builtin_interfaces.msg import Duration
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from pulses import pulse
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

DERIVED = Limits(0.0, 0.0)      # the node's default: limits from the scene


def engine():
    return Engine(Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3), DERIVED)


def msg(times, positions=None, velocities=None, accelerations=None):
    out = JointTrajectory(joint_names=['hub'])
    for i, t in enumerate(times):
        p = JointTrajectoryPoint(time_from_start=Duration(sec=int(t), nanosec=int(round(
            (t % 1) * 1e9)) % 10**9))
        for field, column in (('positions', positions), ('velocities', velocities),
                              ('accelerations', accelerations)):
            if column is not None:
                setattr(p, field, [float(column[i])])
        out.points.append(p)
    return out


def refused(e, kind, value):
    before = (e.plant.state.theta, e.drive.mode, e.accepted)
    with pytest.raises(CommandRefused) as err:
        e.command(kind, value)
    assert (e.plant.state.theta, e.drive.mode, e.accepted) == before
    return str(err.value)


def runs_without_fault(e, seconds):
    for _ in range(int(round(seconds / e.plant.time_step))):
        assert e.step(), e.fault


def test_the_velocity_command_is_refused_as_a_rate_jump():
    assert 'jumps the commanded rate' in refused(engine(), 'velocity', 6.0)


def test_a_velocity_only_trajectory_with_the_same_jump_is_refused():
    # as the trajectory node sends it: a pair of points 1 ns apart at each edge
    text = refused(engine(), 'trajectory', pulse((0.001, 2.0), (6.0, 0.0)))
    assert 'steps the hub rate by 6 rad/s' in text


def test_a_positions_only_trajectory_with_the_same_jump_is_refused():
    # 6 rad/s for 1 ms, then slowly on: the linear pieces step the rate at the knots
    text = refused(engine(), 'trajectory', msg([0.001, 2.0], positions=[0.006, 0.5]))
    assert 'steps the hub rate by' in text


def test_a_jtc_goal_that_ramps_to_6_rad_s_in_1_ms_is_refused_as_an_acceleration_step():
    e = engine()
    e.jtc_options = type(e.jtc_options)(allow_integration_in_goal_trajectories=True)
    text = refused(e, 'jtc', msg([0.001, 2.0], velocities=[6.0, 0.0]))
    assert 'steps the hub acceleration' in text


def test_a_jtc_cubic_that_jumps_the_angle_at_receipt_is_refused():
    text = refused(engine(), 'jtc', msg([0.0, 2.0], positions=[0.3, 0.5], velocities=[0, 0]))
    assert 'a jump in angle' in text


def test_a_gentle_cubic_is_taken_and_runs_without_a_fault():
    e = engine()
    e.command('jtc', msg([4.0], positions=[0.05], velocities=[0.0]))
    runs_without_fault(e, 4.5)
    assert e.plant.hub_angle == pytest.approx(0.05, abs=1e-9)


def test_a_gentle_velocity_only_trajectory_is_taken_and_runs():
    e = engine()
    e.command('trajectory', pulse((0.0, 1.0), (0.1, 0.0)))
    runs_without_fault(e, 1.5)


def test_with_given_limits_the_jump_checks_are_off_as_for_velocity_commands():
    e = Engine(Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3), Limits(10.0, 10.0))
    e.command('velocity', 6.0)
    e2 = Engine(Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3), Limits(10.0, 10.0))
    e2.command('trajectory', pulse((0.001, 2.0), (6.0, 0.0)))


def test_a_trajectory_of_more_points_than_the_bound_is_refused_before_it_is_read():
    class Points(list):
        """Points that fail the test if anything reads one."""

        def __iter__(self):
            raise AssertionError('a point was read')

        def __getitem__(self, i):
            raise AssertionError('a point was read')

    big = JointTrajectory(joint_names=['hub'])
    huge = Points()
    huge.extend([None] * 10_001)
    for kind in ('trajectory', 'jtc'):
        fake = type('Msg', (), {'joint_names': ['hub'], 'points': huge,
                                'header': big.header})()
        text = refused(engine(), kind, fake)
        assert '10001 points, more than the 10000' in text
    assert math.isfinite(engine().plant.hub_angle)


def stamped(m, ns):
    m.header.stamp.sec, m.header.stamp.nanosec = ns // 10**9, ns % 10**9
    return m


def test_hub_trajectory_refuses_what_jtc_refuses():
    e = engine()
    runs_without_fault(e, 1.0)
    extra = msg([1.0], positions=[0.0], velocities=[0.0])
    extra.joint_names = ['hub', 'elbow']
    extra.points[0].positions = [0.0, 0.0]
    extra.points[0].velocities = [0.0, 0.0]
    assert "don't match the controller joints" in refused(e, 'trajectory', extra)
    assert 'is not zero' in refused(e, 'trajectory', msg([1.0], velocities=[0.1]))
    past = stamped(msg([0.2], positions=[0.0], velocities=[0.0]), 500_000_000)   # ends at 0.7 s
    assert 'ends in the past' in refused(e, 'trajectory', past)


def test_hub_trajectory_stamped_ahead_blends_from_the_turning_hub():
    e = engine()
    e.command('velocity', 0.1)
    runs_without_fault(e, 1.0)
    # stamped 2 s ahead: the hub does not stop dead at receipt (that jump is now refused)
    e.command('trajectory', stamped(msg([0.5], positions=[0.3], velocities=[0.0]),
                                    3_000_000_000), 3_000_000_000)   # the node passes the stamp
    rate_at_receipt = e.drive.profile.rate(e.time + 1e-3)
    assert rate_at_receipt == pytest.approx(0.1, abs=1e-3)
    runs_without_fault(e, 3.0)
    assert e.plant.hub_angle == pytest.approx(0.3, abs=1e-9)
