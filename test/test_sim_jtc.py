"""
sim/jtc.py against joint_trajectory_controller's rules (Jazzy), case by case.

Each accepted case is compared on a fine time grid with test/jtc_reference.py,
a sampler written from JTC's documented rules that imports nothing from the
package; each refused case must give JTC's reason.
"""
from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from flexbeam_sim.sim import jtc
from jtc_reference import Reference
import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

INTEGRATE = jtc.Options(allow_integration_in_goal_trajectories=True)


def msg(points, stamp=0.0, joints=('hub',)):
    out = JointTrajectory(joint_names=list(joints))
    ns = int(round(stamp * 1e9))
    out.header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    for p in points:
        q = JointTrajectoryPoint(time_from_start=Duration(
            sec=int(p['t']), nanosec=int(round((p['t'] % 1) * 1e9)) % 10**9))
        for field, key in (('positions', 'p'), ('velocities', 'v'), ('accelerations', 'a')):
            if p.get(key) is not None:
                setattr(q, field, [float(p[key])] * len(joints))
        out.points.append(q)
    return out


def planned(points, stamp, receipt, angle, rate, options=jtc.Options()):
    m = msg(points, stamp)
    jtc.validate(m, int(round(receipt * 1e9)), options)
    start = stamp if stamp else receipt
    return jtc.plan(jtc.points_of(m), start, receipt, angle, rate)


def agrees(points, stamp, receipt, angle, rate, options=jtc.Options(), until=None):
    profile = planned(points, stamp, receipt, angle, rate, options)
    reference = Reference(points, stamp, receipt, angle, rate)
    end = until or (stamp or receipt) + points[-1]['t'] + 1.0
    for t in np.linspace(receipt, end, 2001):
        assert profile.angle(t) == pytest.approx(reference.position(t), abs=1e-9), t
    return profile


def rate(profile, t, h=1e-6):
    return (profile.angle(t + h) - profile.angle(t)) / h


def refused(points, stamp=0.0, now=10.0, options=jtc.Options(), joints=('hub',)):
    with pytest.raises(jtc.Refused) as err:
        jtc.validate(msg(points, stamp, joints), int(round(now * 1e9)), options)
    return str(err.value)


CUBIC = [{'t': 1.0, 'p': 0.2, 'v': 0.1}, {'t': 2.0, 'p': 0.3, 'v': 0.0}]
QUINTIC = [{'t': 1.0, 'p': 0.2, 'v': 0.1, 'a': 0.0}, {'t': 2.0, 'p': 0.3, 'v': 0.0, 'a': 0.0}]


def test_a_future_stamp_blends_from_the_state_at_receipt_and_does_not_stop_the_hub():
    # hub turning at 0.1 rad/s at receipt (t = 10 s), trajectory stamped 2 s ahead
    profile = agrees(CUBIC, 12.0, 10.0, 0.05, 0.1)
    assert rate(profile, 10.0) == pytest.approx(0.1, abs=1e-5)
    assert profile.angle(13.0) == pytest.approx(0.2, abs=1e-12)


def test_a_first_point_later_than_now_is_reached_from_the_hub():
    agrees(CUBIC, 0.0, 10.0, -0.1, 0.05)
    agrees(QUINTIC, 0.0, 10.0, -0.1, 0.05)
    agrees([{'t': 1.0, 'p': 0.2}, {'t': 3.0, 'p': 0.0}], 0.0, 10.0, 0.1, 0.0)


def test_points_in_the_past_are_refused_when_the_trajectory_ends_before_now():
    text = refused(CUBIC, stamp=5.0, now=10.0)
    assert 'ends in the past' in text


def test_a_stamp_in_the_past_follows_the_segment_under_receipt():
    points = [{'t': 0.0, 'p': 0.0, 'v': 0.0}, {'t': 4.0, 'p': 0.4, 'v': 0.0}]
    profile = agrees(points, 8.0, 10.0, 0.0, 0.0)
    assert profile.angle(10.0) == pytest.approx(Reference(points, 8.0, 10.0, 0, 0)
                                                .position(10.0))
    assert profile.angle(10.0) > 0.05       # JTC does not start over from the hub


def test_a_non_zero_final_velocity_is_refused_unless_allowed():
    points = [{'t': 1.0, 'p': 0.2, 'v': 0.1}]
    assert 'is not zero' in refused(points)
    allowed = jtc.Options(allow_nonzero_velocity_at_trajectory_end=True)
    profile = agrees(points, 0.0, 10.0, 0.0, 0.0, allowed)
    assert profile.angle(12.0) == 0.2 and profile.final_rate == 0.0    # holds the position


def test_unknown_and_extra_joints_are_refused():
    assert "don't match the controller joints" in refused(CUBIC, joints=('hub', 'elbow'))
    assert "Incoming joint 'elbow' doesn't match" in refused(CUBIC, joints=('elbow',))


def test_velocity_only_points_are_refused_without_integration():
    text = refused([{'t': 1.0, 'v': 0.1}, {'t': 2.0, 'v': 0.0}])
    assert 'positions (0)' in text and 'allow_integration_in_goal_trajectories' in text


def test_velocity_only_points_are_integrated_with_it():
    points = [{'t': 1.0, 'v': 0.1}, {'t': 2.0, 'v': 0.1}, {'t': 3.0, 'v': 0.0}]
    profile = agrees(points, 0.0, 10.0, 0.3, 0.0, INTEGRATE)
    assert rate(profile, 10.5) == pytest.approx(0.05, abs=1e-5)   # a ramp, not a step
    assert profile.angle(20.0) == pytest.approx(0.3 + 0.05 + 0.1 + 0.05, abs=1e-12)


def test_acceleration_only_points_are_integrated_too():
    points = [{'t': 1.0, 'a': 0.1}, {'t': 2.0, 'a': 0.0}, {'t': 3.0, 'a': 0.0, 'v': 0.0}]
    agrees(points, 0.0, 10.0, 0.0, 0.0, INTEGRATE)


@pytest.mark.parametrize('points, reason', [
    ([], 'Empty trajectory'),
    ([{'t': 1.0, 'p': 0.0}, {'t': 1.0, 'p': 0.1}], 'not strictly increasing'),
    ([{'t': 1.0, 'p': float('nan')}], 'not finite'),
    ([{'t': 1.0, 'p': 0.0, 'a': 1.0}], 'without velocities'),
])
def test_malformed_trajectories_are_refused(points, reason):
    assert reason in refused(points)


def test_efforts_are_refused():
    m = msg(CUBIC)
    m.points[0].effort = [1.0]
    with pytest.raises(jtc.Refused, match='effort'):
        jtc.validate(m, 0)


def test_the_number_of_points_is_bounded():
    many = [{'t': 1.0 + i * 1e-3, 'p': 0.0} for i in range(jtc.MAX_POINTS + 1)]
    assert 'more than the' in refused(many)


def test_goal_tolerances_merge_as_jtc_resolves_them():
    defaults = jtc.Tolerances(path=0.1, goal=0.01, goal_time=0.5)
    merged, why = jtc.goal_tolerances(defaults, 0.0, [('hub', 0.2)], [('hub', -1.0)])
    assert (merged, why) == (jtc.Tolerances(0.2, 0.0, 0.5), '')
    merged, why = jtc.goal_tolerances(defaults, 0.0, [('elbow', 0.2)], [])
    assert merged == defaults and 'does not exist' in why
    merged, why = jtc.goal_tolerances(defaults, -3.0, [], [])
    assert merged == defaults and 'illegal' in why


def test_the_outcome_follows_path_goal_and_goal_time_tolerances():
    profile = planned(CUBIC, 0.0, 0.0, 0.0, 0.0)
    tol = jtc.Tolerances(path=0.01, goal=0.001, goal_time=0.5)
    assert jtc.outcome(profile, tol, 1.0, profile.angle(1.0) + 0.005, False) is None
    assert jtc.outcome(profile, tol, 1.0, profile.angle(1.0) + 0.02, False)[0] == jtc.PATH_VIOLATED
    assert jtc.outcome(profile, tol, 2.0, 0.3, False)[0] == jtc.SUCCEEDED
    assert jtc.outcome(profile, tol, 2.2, 0.31, False) is None          # within goal time
    assert jtc.outcome(profile, tol, 2.6, 0.31, False)[0] == jtc.GOAL_VIOLATED
    assert jtc.outcome(profile, jtc.Tolerances(), 2.0, 0.9, False)[0] == jtc.SUCCEEDED
