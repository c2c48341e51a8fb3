"""
The controller-stack interfaces as a ROS 2 user drives them: action send_goal, service call.

One simulator (`ros2 run flexbeam_sim sim`) in its own namespace and
domain; a JTC-shaped goal through `ros2 action send_goal` succeeds with
feedback, one JTC refuses is rejected, and the simulation_interfaces
services answer.
"""
import re

from cli_support import Background
from cli_support import graph
from cli_support import graph_together
from cli_support import require_ros2
from cli_support import run
import pytest

NS = '/cli_ctl'
ACTION = f'{NS}/joint_trajectory_controller/follow_joint_trajectory'
TYPE = 'control_msgs/action/FollowJointTrajectory'


@pytest.fixture(scope='module')
def sim(tmp_path_factory, module_domain):
    require_ros2()
    folder = tmp_path_factory.mktemp('cli_control')
    node = Background(['ros2', 'run', 'flexbeam_sim', 'sim', '--ros-args', '-r',
                       f'__ns:={NS}'], module_domain, folder / 'sim.log')
    node.wait_for_output('simulating', timeout=60)
    node.domain = module_domain
    if 'not installed' in node.output:
        node.stop()
        pytest.skip('control_msgs or simulation_interfaces is not in this ROS 2: '
                    + node.output[-300:])
    yield node
    node.stop()


def goal(position, velocity, seconds):
    return ('{trajectory: {joint_names: [hub], points: [{positions: [%r], velocities: [%r], '
            'time_from_start: {sec: %d}}]}}' % (position, velocity, seconds))


def test_send_goal_succeeds_with_feedback(sim):
    graph(['ros2', 'action', 'info', ACTION], sim.domain)
    sent = run(['ros2', 'action', 'send_goal', '--feedback', ACTION, TYPE,
                goal(0.01, 0.0, 1)], sim.domain, timeout=90)
    out = sent.stdout
    assert 'Goal accepted' in out and 'Goal finished with status: SUCCEEDED' in out, out
    assert 'error_code: 0' in out and 'Goal successfully reached!' in out, out
    assert out.count('Feedback:') > 10, out[-2000:]


def test_send_goal_jtc_refuses_is_rejected(sim):
    sent = run(['ros2', 'action', 'send_goal', ACTION, TYPE, goal(0.0, 0.3, 1)],
               sim.domain, timeout=90)
    assert 'Goal was rejected' in sent.stdout, sent.stdout
    assert 'is not zero' in sim.output     # JTC's reason, logged by the simulator


def test_simulation_interfaces_services_answer(sim):
    features, state = graph_together([
        ['ros2', 'service', 'call', f'{NS}/sim/get_simulator_features',
         'simulation_interfaces/srv/GetSimulatorFeatures'],
        ['ros2', 'service', 'call', f'{NS}/sim/get_simulation_state',
         'simulation_interfaces/srv/GetSimulationState']], sim.domain)
    listed = re.search(r'features=[^\[]*\[([0-9, ]*)\]', features.stdout)
    assert listed, features.stdout
    assert [int(x) for x in listed.group(1).split(',')] == [20, 22, 24, 25, 26, 31, 32, 33]
    assert 'state=1' in state.stdout.replace(' ', ''), state.stdout     # STATE_PLAYING


def test_the_ros2_control_launch_says_what_is_missing(domain):
    require_ros2()
    launched = run(['ros2', 'launch', 'flexbeam_sim', 'ros2_control.launch.py'], domain,
                   timeout=90)
    if launched.returncode == 0:
        pytest.skip('ros2_control is installed here: the launch ran')
    assert launched.returncode == 1, launched.stdout
    assert 'ros2_control.launch.py needs' in launched.stdout, launched.stdout
