"""
The shipped ros2_control files agree with the simulator (ros2_control itself cannot run here).

urdf/flexbeam.ros2_control.xacro (standalone, each command interface) is
expanded with xacro and read back; config/ros2_controllers.yaml is read as
the controller manager reads it; both must name what the sim node serves.
"""
from pathlib import Path
import xml.etree.ElementTree as ET

from flexbeam_sim.nodes.sim_node import PARAMETERS
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
xacro = pytest.importorskip('xacro')


@pytest.mark.parametrize('interface', ['position', 'velocity', 'effort'])
def test_the_block_declares_one_command_interface_on_topics_the_sim_uses(interface):
    doc = xacro.process_file(str(ROOT / 'urdf' / 'flexbeam.ros2_control.xacro'),
                             mappings={'standalone': 'true', 'command_interface': interface})
    robot = ET.fromstring(doc.toxml())
    (block,) = robot.findall('ros2_control')
    hardware = block.find('hardware')
    assert hardware.find('plugin').text == 'topic_based_ros2_control/TopicBasedSystem'
    params = {p.get('name'): p.text for p in hardware.findall('param')}
    # the launch runs the sim in namespace /flexbeam; its topics are relative
    assert params['joint_commands_topic'] == '/flexbeam/joint_commands'
    assert params['joint_states_topic'] == '/flexbeam/joint_states'
    assert float(params['trigger_joint_command_threshold']) < 0     # always send
    (joint,) = block.findall('joint')
    assert joint.get('name') == 'hub'
    assert [c.get('name') for c in joint.findall('command_interface')] == [interface]
    assert [s.get('name') for s in joint.findall('state_interface')] == \
        ['position', 'velocity', 'effort']
    assert robot.find("joint[@name='hub']").get('type') == 'revolute'


def test_the_controllers_run_on_the_hub_at_the_sim_control_rate():
    config = yaml.safe_load((ROOT / 'config' / 'ros2_controllers.yaml').read_text())
    manager = config['controller_manager']['ros__parameters']
    assert manager['update_rate'] == PARAMETERS['publish_rate'][0]
    assert manager['joint_trajectory_controller']['type'] == \
        'joint_trajectory_controller/JointTrajectoryController'
    jtc = config['joint_trajectory_controller']['ros__parameters']
    assert jtc['joints'] == ['hub'] and jtc['command_interfaces'] == ['position']
    assert jtc['allow_integration_in_goal_trajectories'] == \
        PARAMETERS['allow_integration_in_goal_trajectories'][0]
    for name in ('hub_velocity_controller', 'hub_effort_controller'):
        assert config[name]['ros__parameters']['joints'] == ['hub']
    assert {'joint_state_broadcaster', 'hub_velocity_controller', 'hub_effort_controller'} \
        <= set(manager)
