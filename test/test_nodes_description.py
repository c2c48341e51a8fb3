"""
The sim node as robot_state_publisher sees it, and its place on a shared graph, over real DDS.

robot_state_publisher cannot run here (it is C++, in no wheel): what it
would compute is the forward kinematics of joint_states through the URDF,
which yourdfpy does here from the robot_description the node published.
Its tip_link must be at the simulator's tip and every segment end on the
beam marker's line strip of the same instant, to round-off (the stretch
joints, sim/description.py).
"""
import io
import time

from diagnostic_msgs.msg import DiagnosticStatus
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.sim import description
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from ros_harness import another_context
from ros_harness import ros_context
from ros_harness import Spinner
from ros_harness import stamp_s
from ros_harness import unique_namespace
from ros_harness import wait_for
from std_msgs.msg import Float64
from std_msgs.msg import String
import yourdfpy

ROUND_OFF = 1e-9      # m; the messages carry doubles, the marker's points too


def latched_description(context, namespace):
    """Subscribe late, as a viewer does, and return the robot_description it is given."""
    got = []
    node = Node('viewer', context=context, namespace=namespace)
    node.create_subscription(String, 'robot_description', lambda m: got.append(m.data),
                             QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    spinner = Spinner(context, node)
    try:
        return wait_for(lambda: got and got[-1], what='robot_description')
    finally:
        spinner.stop()
        node.destroy_node()


def posed(parsed, configuration):
    """
    Give the URDF posed at `configuration` (joint name -> value), a fresh model each time.

    Reposing one yourdfpy model keeps a joint's previous transform where the
    new one is within its 1e-8 equality tolerance, which is more than round-off.
    """
    robot = yourdfpy.URDF(robot=parsed.robot, build_scene_graph=True, load_meshes=False)
    robot.update_cfg(configuration)
    return robot


def distance_to_strip(point, strip):
    """Give the distance from a point to a line strip (its vertices in order)."""
    a, b = strip[:-1], strip[1:]
    ab = b - a
    t = np.clip(np.einsum('ij,ij->i', point - a, ab) / np.einsum('ij,ij->i', ab, ab), 0, 1)
    return np.hypot(*(a + t[:, None] * ab - point).T).min()


@pytest.mark.parametrize('scene, grid_points, segments', [
    ('scenes/thesis.yaml', 20, 10), ('scenes/thesis.yaml', 60, 7),
    ('scenes/payload.yaml', 30, 12)])
def test_forward_kinematics_of_joint_states_follow_the_beam(make_sim, scene, grid_points,
                                                            segments):
    sim = make_sim(scene=scene, grid_points=grid_points, beam_segments=segments,
                   publish_rate=100.0, marker_rate=100.0)
    urdf = latched_description(sim.context, sim.ns)
    assert urdf == description.robot_description(load_scene(scene), segments)
    parsed = yourdfpy.URDF.load(io.StringIO(urdf), build_scene_graph=False, load_meshes=False)
    if load_scene(scene).drive == 'torque':
        sim.cmd_torque.publish(Float64(data=0.002))
    else:
        sim.cmd_velocity.publish(Float64(data=0.4))
    sim.wait_commands(accepted=1)
    sim.run_until(0.3)
    wait_for(lambda: sim.markers and stamp_s(sim.markers[-1]) >= 0.3 - 1e-9, what='marker')
    markers = {stamp_s(m): m for m in sim.markers}
    for state in sim.joint_states[-10:]:
        marker = markers[stamp_s(state)]
        assert tuple(state.name) == description.joint_names(segments)
        robot = posed(parsed, dict(zip(state.name, state.position)))
        strip = np.array([[p.x, p.y] for p in marker.points[1:]])    # [0] is the hub centre
        for i in range(1, segments + 1):
            end = robot.get_transform(f'beam_{i}_end', 'world')[:2, 3]
            assert distance_to_strip(end, strip) < ROUND_OFF, (i, stamp_s(state))
        at_tip = robot.get_transform('tip_link', 'world')[:2, 3]
        assert np.abs(at_tip - strip[-1]).max() < ROUND_OFF
    # the simulator's tip (paused at 0.3 s): tip/deflection at r0 + L, turned by the hub angle
    plant = sim.node.engine.plant
    tip = wait_for(lambda: sim.tips and sim.tips[-1] == plant.tip_deflection and sim.tips[-1],
                   what='the last tip deflection')
    beam = load_scene(scene).beam
    c, s = np.cos(state.position[0]), np.sin(state.position[0])
    r = beam.hub_radius + beam.length
    assert np.abs(at_tip - [c * r - s * tip, s * r + c * tip]).max() < ROUND_OFF
    assert abs(sim.tips[-1]) > 1e-4           # the beam did bend: the check means something


def test_diagnostics_are_on_the_absolute_topic_under_the_nodes_full_name(make_sim):
    sim = make_sim()
    names = {status.name for status in sim.diagnostics.status}
    assert f'{sim.ns}/sim: clock' in names and f'{sim.ns}/sim: graph' in names
    assert sim.node.output_publishers['diagnostics'].topic_name == '/diagnostics'


def test_the_limits_in_force_are_in_diagnostics_while_the_parameter_says_0(make_sim):
    sim = make_sim()
    derived = sim.node.engine.derived.limits
    assert sim.node.get_parameter('max_velocity').value == 0.0
    assert float(sim.value('drive', 'max velocity (rad/s)')) == derived.max_velocity > 0
    assert float(sim.value('drive', 'max torque (N m)')) == derived.max_torque > 0


def test_publish_clock_false_leaves_clock_to_another_simulator(make_sim):
    sim = make_sim(publish_clock=False)
    assert sim.node.count_publishers('/clock') == 0
    sim.cmd_velocity.publish(Float64(data=0.1))
    sim.run_until(0.05)
    assert sim.clocks == [] and sim.joint_states
    result = sim.node.set_parameters([Parameter('publish_clock', value=True)])[0]
    assert not result.successful and 'read-only' in result.reason


def test_a_second_node_of_the_same_full_name_is_reported_by_both(make_sim, capfd):
    sim = make_sim()
    wait_for(lambda: sim.status('graph').level == DiagnosticStatus.OK, what='graph OK')
    with another_context(sim.domain) as other:
        twin = SimNode(context=other, namespace=sim.ns, parameter_overrides=[
            Parameter('real_time_factor', value=0.0), Parameter('stop_time', value=0.01),
            Parameter('diagnostics_period', value=0.05)])
        spinner = Spinner(other, twin)
        try:
            status = wait_for(lambda: (s := sim.status('graph')).level == DiagnosticStatus.ERROR
                              and s, what='ERROR')
            assert status.message == f'1 other node(s) named {sim.ns}/sim on this domain'
            wait_for(lambda: twin._duplicates.others == 1, what='the newcomer sees the first')
        finally:
            spinner.stop()
            twin.destroy_node()
    status = wait_for(lambda: (s := sim.status('graph')).level == DiagnosticStatus.OK and s,
                      what='OK again')
    assert status.message == f'the only node named {sim.ns}/sim'
    log = capfd.readouterr().err
    assert f'1 other node(s) named {sim.ns}/sim on this domain: parameter sets' in log
    assert f'the other node named {sim.ns}/sim is gone' in log


def test_a_node_name_given_to_the_process_leaves_the_helper_nodes_their_own():
    # ros2 launch's Node(name=...) passes `-r __node:=NAME` to the whole process, so
    # it would rename the helper nodes too: three nodes of one name, a duplicate
    ns = unique_namespace()
    with ros_context(args=['sim', '--ros-args', '-r', '__node:=arm']) as (context, _):
        sim = SimNode(context=context, namespace=ns, parameter_overrides=[
            Parameter('real_time_factor', value=0.0), Parameter('stop_time', value=0.01)])
        try:
            assert sim.get_name() == 'arm'

            def names():
                return sorted(n for n, space in sim.get_node_names_and_namespaces()
                              if space == ns)
            wait_for(lambda: len(names()) >= 3, what='the three nodes on the graph')
            time.sleep(0.5)         # a fourth would show by now
            assert names() == ['arm', 'arm_commands', 'arm_control']
        finally:
            sim.destroy_node()


def test_a_scene_change_publishes_the_new_robot_description(make_sim):
    sim = make_sim(scene='scenes/thesis.yaml', beam_segments=3)
    assert '<link name="payload_link"' not in latched_description(sim.context, sim.ns)
    (result,) = sim.set_params(scene='scenes/payload.yaml')
    assert result.successful, result.reason
    sim.run_until(0.1)      # the rebuilt model swaps in between steps
    expected = description.robot_description(load_scene('scenes/payload.yaml'), 3)
    wait_for(lambda: latched_description(sim.context, sim.ns) == expected,
             what='the payload scene in robot_description')
