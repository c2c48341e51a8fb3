"""
hub/trajectory under joint_trajectory_controller's rules (issue 24 item 3), without ROS.

The Engine takes the topic's trajectories (kind 'trajectory') as JTC takes
its ~/joint_trajectory topic.  Each accepted case runs the engine and
compares the hub angle at every step end with test/jtc_reference.py, a
sampler written from JTC's documented rules that imports nothing from the
package; each refused case must give JTC's reason, and change nothing.
The planned pulse sent as pairs of points (positions with velocities) must
pass the jump checks and come out as the held-rate pulse.
"""
from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning.edges import held_rate_points
from flexbeam_sim.sim import jtc
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from jtc_reference import Reference
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

DT = 1e-3
GIVEN = Limits(5.0, 5.0)        # given limits: no jump checks (they are tested below)
DERIVED = Limits(0.0, 0.0)      # the node's default


def engine(limits=GIVEN, integrate=False, method='fd-staggered'):
    e = Engine(Plant(load_scene('scenes/thesis.yaml'), 20, DT, method), limits)
    e.jtc_options = jtc.Options(allow_integration_in_goal_trajectories=integrate)
    return e


def msg(points, stamp=0.0):
    out = JointTrajectory(joint_names=['hub'])
    ns = int(round(stamp * 1e9))
    out.header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    for p in points:
        ns = int(round(p['t'] * 1e9))
        q = JointTrajectoryPoint(time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9))
        for field, key in (('positions', 'p'), ('velocities', 'v'), ('accelerations', 'a')):
            if p.get(key) is not None:
                setattr(q, field, [float(p[key])])
        out.points.append(q)
    return out


def run_to(e, t):
    while e.time < t - 1e-9:
        assert e.step(), e.fault


def follows_reference(e, points, stamp=0.0, seconds=3.0):
    """Send on the topic at the engine's present time; the hub at each step end as JTC's."""
    receipt = e.time
    reference = Reference(points, stamp, receipt, e.plant.hub_angle, e.plant.hub_rate)
    e.command('trajectory', msg(points, stamp), int(round(stamp * 1e9)))
    worst = 0.0
    for _ in range(int(round(seconds / DT))):
        assert e.step(), e.fault
        worst = max(worst, abs(e.plant.hub_angle - reference.position(e.time)))
    assert worst < 1e-9
    return reference


def refused(e, points, stamp=0.0):
    before = (e.plant.state.theta, e.drive.mode, e.accepted)
    with pytest.raises(CommandRefused) as err:
        e.command('trajectory', msg(points, stamp), int(round(stamp * 1e9)))
    assert (e.plant.state.theta, e.drive.mode, e.accepted) == before
    return str(err.value)


VELOCITY_ONLY = [{'t': 0.5, 'v': 0.2}, {'t': 1.0, 'v': 0.2}, {'t': 1.5, 'v': 0.0}]


def test_velocity_only_points_are_refused_with_jtcs_reason_by_default():
    text = refused(engine(), VELOCITY_ONLY)
    assert 'Mismatch between joint_names size (1) and positions (0) at point #0' in text
    assert 'allow_integration_in_goal_trajectories' in text


def test_velocity_and_acceleration_points_without_positions_are_refused_too():
    text = refused(engine(), [{'t': 0.5, 'v': 0.1, 'a': 0.2}, {'t': 1.0, 'v': 0.0, 'a': 0.0}])
    assert 'positions (0) at point #0' in text


def test_with_integration_velocity_only_points_are_integrated_as_jtc_does():
    e = engine(integrate=True)
    run_to(e, 0.2)
    follows_reference(e, VELOCITY_ONLY)
    # a ramp from rest to 0.2 rad/s over the first 0.5 s, not a held step
    assert e.plant.hub_angle == pytest.approx(0.05 + 0.1 + 0.05, abs=1e-12)


def test_with_integration_velocities_and_accelerations_are_integrated_as_jtc_does():
    e = engine(integrate=True)
    e.command('velocity', 0.05)
    run_to(e, 0.3)
    follows_reference(e, [{'t': 0.5, 'v': 0.1, 'a': 0.2}, {'t': 1.0, 'v': 0.1, 'a': 0.0},
                          {'t': 1.4, 'v': 0.0, 'a': 0.0}])


def test_a_stamp_in_the_past_with_its_first_point_ahead_is_reached_at_stamp_plus_time():
    e = engine()
    run_to(e, 1.0)
    # stamped 0.2 s ago: the first point is due at 1.3 s, not 0.5 s after receipt
    points = [{'t': 0.5, 'p': 0.0, 'v': 0.0}, {'t': 1.5, 'p': 0.2, 'v': 0.0}]
    follows_reference(e, points, stamp=0.8)
    assert e.plant.hub_angle == pytest.approx(0.2, abs=1e-12)


def test_a_stamp_in_the_past_is_sampled_at_now_its_past_points_skipped():
    e = engine()
    run_to(e, 1.0)
    # receipt 0.2 s into the first (resting) segment: the motion runs from 1.3 s to 2.3 s
    points = [{'t': 0.0, 'p': 0.0, 'v': 0.0}, {'t': 0.5, 'p': 0.0, 'v': 0.0},
              {'t': 1.5, 'p': 0.2, 'v': 0.0}]
    reference = follows_reference(e, points, stamp=0.8, seconds=1.0)
    assert e.plant.hub_angle == pytest.approx(reference.position(2.0), abs=1e-12)
    assert 0.0 < e.plant.hub_angle < 0.2


def test_a_stamp_in_the_past_whose_present_point_is_away_from_the_hub_is_refused():
    e = engine()
    run_to(e, 1.0)
    # 0.7 s into the moving segment: JTC would jump the hub there; this plant refuses jumps
    points = [{'t': 0.0, 'p': 0.0, 'v': 0.0}, {'t': 1.0, 'p': 0.2, 'v': 0.0}]
    assert 'puts the hub at' in refused(e, points, stamp=0.3)


def test_a_trajectory_entirely_in_the_past_is_refused():
    e = engine()
    run_to(e, 1.0)
    assert 'ends in the past' in refused(e, [{'t': 0.2, 'p': 0.0, 'v': 0.0}], stamp=0.5)


def test_a_first_point_later_than_now_is_reached_from_the_turning_hub():
    e = engine()
    e.command('velocity', 0.1)
    run_to(e, 0.5)
    follows_reference(e, [{'t': 0.6, 'p': 0.15, 'v': 0.0}])


def test_a_future_stamp_is_reached_from_the_turning_hub():
    e = engine()
    e.command('velocity', 0.1)
    run_to(e, 0.5)
    follows_reference(e, [{'t': 0.3, 'p': 0.2, 'v': 0.0, 'a': 0.0}], stamp=1.0)


# -- the planned pulse, sent as positions with velocities (planning/edges.py) -----------
RATE, TE = 0.3, 0.4567891      # edges off the step grid


def pulse_message(times, rates, angle=0.0):
    points = held_rate_points(times, rates, angle)
    out = JointTrajectory(joint_names=['hub'])
    for ns, p, v in points:
        out.points.append(JointTrajectoryPoint(
            positions=[p], velocities=[v],
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    return out


def test_pairs_of_points_lie_on_the_held_rate_pulse_with_its_velocities():
    points = held_rate_points((0.0, TE), (RATE, 0.0), 0.25)
    steps = VelocitySteps((0.0, TE), (RATE, 0.0))
    assert [v for _, _, v in points] == [0.0, RATE, RATE, 0.0]
    for ns, p, _ in points:
        # the pulse delayed by half a nanosecond: each pair straddles its edge
        assert p == pytest.approx(0.25 + steps.angle(ns * 1e-9 - 0.5e-9), abs=1e-15)


@pytest.mark.parametrize('method', ['fd-staggered', 'hermite', 'hermite-exact'])
def test_the_pulse_as_pairs_passes_the_jump_checks_and_is_the_held_rate_pulse(method):
    e = engine(DERIVED, method=method)
    e.command('trajectory', pulse_message((0.0, TE), (RATE, 0.0)))
    # the same pulse as held rates, stepped by the plant itself
    # (delayed by half a nanosecond: each pair straddles its edge)
    delay = 0.5e-9
    steps = VelocitySteps((delay, TE + delay), (RATE, 0.0))
    plant = Plant(load_scene('scenes/thesis.yaml'), 20, DT, method)
    for k in range(1, 601):
        assert e.step(), e.fault
        t0, t1 = (k - 1) * DT, k * DT
        edge = next((t for t in steps.times if t0 < t < t1), None)
        if edge is not None and plant.splits_steps:
            plant.step_rates([(edge - t0, steps.velocity(t0)), (t1 - edge, steps.velocity(t1))])
        else:
            plant.step_angle(steps.angle(t1))
        assert e.plant.hub_angle == pytest.approx(plant.hub_angle, abs=1e-12)
    assert e.plant.tip_deflection == pytest.approx(plant.tip_deflection, rel=1e-6, abs=1e-12)
    assert e.plant.hub_angle == pytest.approx(RATE * TE, abs=1e-12)


def test_the_pulse_as_pairs_goes_as_held_rates_between_its_edges():
    e = engine(DERIVED, method='hermite')
    e.command('trajectory', pulse_message((0.0, TE), (RATE, 0.0)))
    rate, end = e.drive.profile.segment(0.1)
    assert rate == RATE and end == pytest.approx(TE + 0.5e-9 - 0.5e-9, abs=1e-15)


def test_a_pair_with_a_rate_jump_beyond_the_bound_is_refused_as_a_rate_jump():
    text = refused(engine(DERIVED), [{'t': 0.0, 'p': 0.0, 'v': 0.0},
                                     {'t': 1e-9, 'p': 3e-9, 'v': 6.0},
                                     {'t': 1.0, 'p': 3e-9 + 6.0 * (1.0 - 1e-9), 'v': 6.0},
                                     {'t': 2.0, 'p': 9.0, 'v': 0.0}])
    assert 'steps the hub rate by 6 rad/s' in text


def test_a_ramp_longer_than_a_step_is_still_held_to_the_acceleration_step():
    text = refused(engine(DERIVED), [{'t': 0.0, 'p': 0.0, 'v': 0.0},
                                     {'t': 0.002, 'p': 0.0001, 'v': 0.1},
                                     {'t': 1.0, 'p': 0.0001 + 0.1 * 0.998, 'v': 0.1},
                                     {'t': 1.002, 'p': 0.0002 + 0.1 * 0.998, 'v': 0.0}])
    assert 'steps the hub acceleration' in text
