"""
The sim node driven by the ROS controller stack, over real DDS (nodes/control_interfaces.py).

- joint_commands shaped exactly as topic_based_ros2_control's TopicBasedSystem
  publishes them drive the hub bit for bit as the Float64 command topics do;
- FollowJointTrajectory through an rclpy ActionClient: feedback, success,
  tolerances, preemption, cancel, rejection;
- simulation_interfaces: features, state, stepping, reset.

control_msgs and simulation_interfaces come from the ROS toolbox
(/work/main/.ros2cli/interfaces_ws/install on PYTHONPATH and LD_LIBRARY_PATH);
without them these tests skip.
"""
import threading

from builtin_interfaces.msg import Duration
import pytest
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_harness import HOLD
from ros_harness import wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

FollowJointTrajectory = pytest.importorskip('control_msgs.action').FollowJointTrajectory
JointTolerance = pytest.importorskip('control_msgs.msg').JointTolerance
si_srv = pytest.importorskip('simulation_interfaces.srv')
si_msg = pytest.importorskip('simulation_interfaces.msg')
SimulateSteps = pytest.importorskip('simulation_interfaces.action').SimulateSteps
Result, SimulationState = si_msg.Result, si_msg.SimulationState
SimulatorFeatures = si_msg.SimulatorFeatures


class Client:
    """A node of its own, spun single-threaded (rclpy's action client needs coroutines)."""

    def __init__(self, sim):
        self.node = Node('client', context=sim.context, namespace=sim.ns)
        self.executor = SingleThreadedExecutor(context=sim.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()

    def call(self, srv, name, request):
        client = self.node.create_client(srv, f'{self.ns}/sim/{name}')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        wait_for(future.done, what=name)
        return future.result()

    @property
    def ns(self):
        return self.node.get_namespace()


@pytest.fixture
def client_of():
    made = []

    def make(sim):
        made.append(Client(sim))
        return made[-1]
    yield make
    for c in made:
        c.close()


def topic_based_command(node, **fields):
    """Build a JointState as TopicBasedSystem::write() fills it for a one-joint block."""
    msg = JointState(name=['hub'])
    msg.header.stamp = node.get_clock().now().to_msg()
    for field, value in fields.items():
        setattr(msg, field, [float(value)])
    return msg


def run_commands(sim, send, commands):
    """Send each command at its time (paused there), then run to 1.2 s; the joint states."""
    # single steps: whether a held stretch goes as one product is timed (engine.py), and a
    # product's round-off differs from the steps'
    sim.node.engine.several_at_once = False
    for i, (t, value) in enumerate(commands):
        if t > HOLD:
            sim.run_until(t)
        send(value)
        sim.wait_commands(accepted=i + 1)
    sim.run_until(1.2)
    return [(m.header.stamp.sec, m.header.stamp.nanosec, m.position[0], m.velocity[0],
             m.effort[0]) for m in sim.joint_states], list(sim.tips)


@pytest.mark.parametrize('field, topic, values', [
    ('velocity', 'hub/cmd_velocity', [0.1, 0.25, -0.05]),
    ('effort', 'hub/cmd_torque', [0.002, -0.001, 0.0]),
])
def test_topic_based_commands_drive_the_hub_as_the_float64_topics_bit_for_bit(
        make_sim, field, topic, values):
    times = [HOLD, 0.4, 0.8]
    a = make_sim()
    float_pub = a.cmd_velocity if field == 'velocity' else a.cmd_torque
    by_float = run_commands(a, lambda v: float_pub.publish(Float64(data=v)),
                            list(zip(times, values)))
    b = make_sim()
    pub = b.probe.create_publisher(JointState, 'joint_commands', 1)    # TopicBasedSystem: QoS(1)
    wait_for(lambda: pub.get_subscription_count() > 0, what='joint_commands subscription')
    by_joint_state = run_commands(
        b, lambda v: pub.publish(topic_based_command(b.probe, **{field: v})),
        list(zip(times, values)))
    assert len(by_float[0]) > 100
    assert by_joint_state[0] == by_float[0]
    # the probes may have heard a different number of the first tip publications
    n = min(len(by_joint_state[1]), len(by_float[1]))
    assert n > 100 and by_joint_state[1][-n:] == by_float[1][-n:]


def test_a_position_command_turns_the_hub_toward_it_as_gazebo_does(make_sim):
    sim = make_sim()
    pub = sim.probe.create_publisher(JointState, 'joint_commands', 1)
    wait_for(lambda: pub.get_subscription_count() > 0, what='joint_commands subscription')
    pub.publish(topic_based_command(sim.probe, position=0.002))
    sim.wait_commands(accepted=1)
    sim.run_until(0.05)
    # gain 1, control rate 100 Hz: 0.002 rad * 100 /s = 0.2 rad/s, held
    assert sim.joint_states[-1].velocity[0] == pytest.approx(0.2, abs=1e-12)


def test_a_joint_command_filling_two_fields_is_refused(make_sim):
    sim = make_sim()
    pub = sim.probe.create_publisher(JointState, 'joint_commands', 1)
    wait_for(lambda: pub.get_subscription_count() > 0, what='joint_commands subscription')
    pub.publish(topic_based_command(sim.probe, position=0.0, velocity=0.1))
    sim.wait_commands(refused=1)
    assert 'fills position, velocity' in sim.node.engine.last_refusal


# -- FollowJointTrajectory ------------------------------------------------------------------
def goal(points, **tolerances):
    g = FollowJointTrajectory.Goal()
    g.trajectory = JointTrajectory(joint_names=['hub'])
    for t, p, v in points:
        ns = int(round(t * 1e9))
        g.trajectory.points.append(JointTrajectoryPoint(
            positions=[p], velocities=[v],
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    for key, value in tolerances.items():
        setattr(g, key, value)
    return g


def send(action, g):
    feedback = []
    future = action.send_goal_async(g, feedback_callback=feedback.append)
    wait_for(future.done, what='goal response')
    return future.result(), feedback


def result_of(handle, sim=None, until=None):
    future = handle.get_result_async()
    if until is not None:
        sim.run_until(until)
    wait_for(future.done, what='result')
    return future.result()


def action_of(sim, client):
    action = ActionClient(client.node, FollowJointTrajectory,
                          'joint_trajectory_controller/follow_joint_trajectory')
    assert action.wait_for_server(timeout_sec=10.0)
    return action


SMOOTH = [(2.0, 0.02, 0.0)]


def test_a_goal_is_followed_with_feedback_and_succeeds(make_sim, client_of):
    sim = make_sim()
    action = action_of(sim, client_of(sim))
    handle, feedback = send(action, goal(SMOOTH))
    assert handle.accepted
    result = result_of(handle, sim, 2.5)
    assert result.status == 4 and result.result.error_code == 0     # SUCCEEDED, SUCCESSFUL
    assert result.result.error_string == 'Goal successfully reached!'
    assert len(feedback) > 150          # every state publication (100 Hz) over 2 s
    last = feedback[-1].feedback
    assert last.joint_names == ['hub'] and len(last.error.positions) == 1
    assert sim.joint_states[-1].position[0] == pytest.approx(0.02, abs=1e-9)


def test_a_path_tolerance_violation_aborts(make_sim, client_of):
    sim = make_sim(**{'scene': 'scenes/noisy_sensors.yaml'})
    action = action_of(sim, client_of(sim))
    handle, _ = send(action, goal(SMOOTH, path_tolerance=[JointTolerance(name='hub',
                                                                         position=1e-9)]))
    result = result_of(handle, sim, 1.0)
    assert result.status == 6 and result.result.error_code == -4    # ABORTED, PATH_TOLERANCE


def test_a_new_goal_preempts_the_active_one(make_sim, client_of):
    sim = make_sim()
    action = action_of(sim, client_of(sim))
    first, _ = send(action, goal([(4.0, 0.02, 0.0)]))
    first_result = first.get_result_async()
    sim.run_until(0.5)
    second, _ = send(action, goal([(4.0, 0.0, 0.0)]))
    assert second.accepted
    wait_for(first_result.done, what='first result')
    r = first_result.result()
    assert r.status == 6 and r.result.error_code == -1
    assert r.result.error_string == 'Current goal preempted by new incoming action.'


def test_a_cancel_ends_the_goal_and_brings_the_hub_to_rest(make_sim, client_of):
    sim = make_sim()
    action = action_of(sim, client_of(sim))
    handle, _ = send(action, goal([(4.0, 0.02, 0.0)]))
    sim.run_until(1.0)
    cancel = handle.cancel_goal_async()
    wait_for(cancel.done, what='cancel response')
    result = result_of(handle)
    assert result.status == 5        # CANCELED
    sim.run_until(2.0)
    assert abs(sim.joint_states[-1].velocity[0]) < 1e-9


@pytest.mark.parametrize('names, points', [
    (['hub', 'elbow'], [(1.0, 0.0, 0.0)]),
    (['hub'], [(1.0, 0.0, 0.3)]),         # non-zero final velocity
])
def test_goals_jtc_refuses_are_rejected(make_sim, client_of, names, points):
    sim = make_sim()
    action = action_of(sim, client_of(sim))
    g = goal(points)
    g.trajectory.joint_names = names
    for p in g.trajectory.points:
        p.positions = p.positions * len(names)
        p.velocities = p.velocities * len(names)
    handle, _ = send(action, g)
    assert not handle.accepted
    assert sim.node.engine.drive.mode == 'velocity'


# -- simulation_interfaces -----------------------------------------------------------------
def test_simulation_interfaces_pause_step_and_reset(make_sim, client_of):
    sim = make_sim()
    client = client_of(sim)
    features = client.call(si_srv.GetSimulatorFeatures, 'get_simulator_features',
                           si_srv.GetSimulatorFeatures.Request()).features.features
    assert SimulatorFeatures.STEP_SIMULATION_ACTION in features
    assert SimulatorFeatures.SPAWNING not in features
    assert SimulatorFeatures.SIMULATION_RESET_TIME not in features

    def state():
        return client.call(si_srv.GetSimulationState, 'get_simulation_state',
                           si_srv.GetSimulationState.Request()).state.state

    assert state() == SimulationState.STATE_PLAYING
    step = client.call(si_srv.StepSimulation, 'step_simulation',
                       si_srv.StepSimulation.Request(steps=5))
    assert step.result.result == Result.RESULT_OPERATION_FAILED     # not paused
    request = si_srv.SetSimulationState.Request()
    request.state.state = SimulationState.STATE_PAUSED
    assert client.call(si_srv.SetSimulationState, 'set_simulation_state',
                       request).result.result == Result.RESULT_OK
    assert state() == SimulationState.STATE_PAUSED
    (done,) = sim.set_params(stop_time=100.0)      # the harness's hold: paused instead now
    assert done.successful
    before = sim.node.engine.steps
    step = client.call(si_srv.StepSimulation, 'step_simulation',
                       si_srv.StepSimulation.Request(steps=37))
    assert step.result.result == Result.RESULT_OK
    assert sim.node.engine.steps == before + 37       # answered once they are taken
    sim.cmd_velocity.publish(Float64(data=0.1))
    sim.wait_commands(accepted=1)
    step = client.call(si_srv.StepSimulation, 'step_simulation',
                       si_srv.StepSimulation.Request(steps=100))
    assert sim.node.engine.plant.hub_angle == pytest.approx(0.1 * 0.1, abs=1e-12)

    action = ActionClient(client.node, SimulateSteps, f'{client.ns}/sim/simulate_steps')
    assert action.wait_for_server(timeout_sec=10.0)
    future = action.send_goal_async(SimulateSteps.Goal(steps=200))
    wait_for(future.done, what='simulate_steps goal')
    result = future.result().get_result_async()
    wait_for(result.done, what='simulate_steps result')
    assert result.result().result.result.result == Result.RESULT_OK
    assert sim.node.engine.plant.hub_angle == pytest.approx(0.1 * 0.3, abs=1e-12)

    request.state.state = SimulationState.STATE_STOPPED
    client.call(si_srv.SetSimulationState, 'set_simulation_state', request)
    assert state() == SimulationState.STATE_STOPPED
    assert sim.node.engine.plant.hub_angle == 0.0
    reset = si_srv.ResetSimulation.Request(scope=si_srv.ResetSimulation.Request.SCOPE_TIME)
    assert client.call(si_srv.ResetSimulation, 'reset_simulation', reset).result.result == \
        Result.RESULT_FEATURE_UNSUPPORTED
    request.state.state = SimulationState.STATE_PLAYING
    client.call(si_srv.SetSimulationState, 'set_simulation_state', request)
    assert state() == SimulationState.STATE_PLAYING
