"""
hub/trajectory follows joint_trajectory_controller (Jazzy) over real DDS (issue 24 item 3).

Each trajectory comes in through the topic; the hub angle in every
joint_states is compared with test/jtc_reference.py, a sampler written from
JTC's documented rules that imports nothing from the package.  The trajectory
node sends positions with velocities, from the hub's angle, and JTC's rules
(integration refused, the default) take them.
"""
from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from flexbeam_sim.nodes.trajectory_node import EXIT_OK
from flexbeam_sim.nodes.trajectory_node import TrajectoryNode
from jtc_reference import Reference
import pytest
from rclpy.parameter import Parameter
from ros_harness import HOLD
from ros_harness import stamp_s
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint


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


def follows(sim, reference, after, until):
    """Run to `until`; every joint_states after `after` has the reference's hub angle."""
    sim.run_until(until)
    states = [m for m in sim.joint_states if stamp_s(m) > after + 1e-9]
    assert len(states) >= round((until - after) * 100) - 1
    worst = max(abs(m.position[0] - reference.position(stamp_s(m))) for m in states)
    assert worst < 1e-9


VELOCITY_ONLY = [{'t': 0.5, 'v': 0.2}, {'t': 1.0, 'v': 0.2}, {'t': 1.5, 'v': 0.0}]


def test_velocity_only_points_are_refused_with_jtcs_reason(make_sim):
    sim = make_sim(publish_rate=100.0)
    sim.trajectory.publish(msg(VELOCITY_ONLY))
    sim.wait_commands(refused=1)
    text = sim.value('drive', 'last refusal')
    assert 'positions (0) at point #0' in text
    assert 'allow_integration_in_goal_trajectories' in text
    assert sim.run_until(0.5).position[0] == 0.0


def test_with_integration_velocity_only_points_are_integrated_as_jtc_does(make_sim):
    sim = make_sim(publish_rate=100.0, allow_integration_in_goal_trajectories=True)
    sim.trajectory.publish(msg(VELOCITY_ONLY))
    sim.wait_commands(accepted=1)
    follows(sim, Reference(VELOCITY_ONLY, 0.0, HOLD, 0.0, 0.0), HOLD, 2.0)
    assert sim.joint_states[-1].position[0] == pytest.approx(0.2, abs=1e-12)


def test_with_integration_velocities_and_accelerations_are_integrated(make_sim):
    sim = make_sim(publish_rate=100.0, allow_integration_in_goal_trajectories=True)
    points = [{'t': 0.5, 'v': 0.1, 'a': 0.2}, {'t': 1.0, 'v': 0.1, 'a': 0.0},
              {'t': 1.4, 'v': 0.0, 'a': 0.0}]
    sim.trajectory.publish(msg(points))
    sim.wait_commands(accepted=1)
    follows(sim, Reference(points, 0.0, HOLD, 0.0, 0.0), HOLD, 2.0)


def test_a_stamp_in_the_past_is_sampled_at_now(make_sim):
    sim = make_sim(publish_rate=100.0)
    sim.run_until(1.0)
    # stamped 0.2 s ago, its first (resting) segment under receipt: the move runs 1.3 .. 2.3 s
    points = [{'t': 0.0, 'p': 0.0, 'v': 0.0}, {'t': 0.5, 'p': 0.0, 'v': 0.0},
              {'t': 1.5, 'p': 0.2, 'v': 0.0}]
    sim.trajectory.publish(msg(points, stamp=0.8))
    sim.wait_commands(accepted=1)
    follows(sim, Reference(points, 0.8, 1.0, 0.0, 0.0), 1.0, 2.5)


def test_a_stamp_in_the_past_away_from_the_hub_is_refused(make_sim):
    sim = make_sim(publish_rate=100.0)
    sim.run_until(1.0)
    points = [{'t': 0.0, 'p': 0.0, 'v': 0.0}, {'t': 1.0, 'p': 0.2, 'v': 0.0}]
    sim.trajectory.publish(msg(points, stamp=0.3))     # 0.7 s into the move
    sim.wait_commands(refused=1)
    assert 'puts the hub at' in sim.value('drive', 'last refusal')


def test_a_first_point_later_than_now_is_reached_from_the_turning_hub(make_sim):
    sim = make_sim(publish_rate=100.0)
    sim.cmd_velocity.publish(Float64(data=0.1))
    sim.wait_commands(accepted=1)
    state = sim.run_until(0.5)
    points = [{'t': 0.6, 'p': 0.15, 'v': 0.0}]
    sim.trajectory.publish(msg(points))
    sim.wait_commands(accepted=2)
    follows(sim, Reference(points, 0.0, 0.5, state.position[0], 0.1), 0.5, 1.5)


def test_the_trajectory_node_sends_positions_with_velocities_from_the_hub(make_sim):
    sim = make_sim(publish_rate=100.0)
    sim.cmd_velocity.publish(Float64(data=0.2))     # the hub turned away from 0, then stopped
    sim.wait_commands(accepted=1)
    sim.run_until(0.5)
    sim.cmd_velocity.publish(Float64(data=0.0))
    sim.wait_commands(accepted=2)
    start = sim.run_until(0.6).position[0]       # at rest from 0.5 s on
    # a short pulse (0.2 rad in 1 s), planned for the simulator's model as by default
    node = TrajectoryNode(context=sim.context, namespace=sim.ns, parameter_overrides=[
        Parameter('wait_timeout', value=20.0), Parameter('angle', value=0.2),
        Parameter('final_time', value=1.0)])
    sent, build = [], node.trajectory_message      # what it publishes
    node.trajectory_message = lambda angle: sent.append(build(angle)) or sent[-1]
    try:
        sent_at = sim.show_state_to(node)       # paused, it would publish no joint_states
        assert node.run(out=lambda text: None) == EXIT_OK
    finally:
        node.destroy_node()
    points = sent[0].points
    assert all(len(p.positions) == 1 and len(p.velocities) == 1 for p in points)
    assert points[0].positions[0] == start and points[-1].velocities[0] == 0.0
    sim.wait_commands(accepted=3)           # taken with integration refused, JTC's default
    plan = node.plan
    sim.run_until(round(sent_at + plan.duration + 0.1, 2))
    assert sim.joint_states[-1].position[0] == pytest.approx(start + plan.angle, abs=1e-9)
    assert sim.node.engine.fault is None
