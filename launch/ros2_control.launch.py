"""
The simulator under ros2_control through topics (topic_based_ros2_control), where installed.

    ros2 launch flexbeam_sim ros2_control.launch.py [command_interface:=position|velocity|effort]

Starts the simulator in namespace /flexbeam (node /flexbeam/sim, topics
/flexbeam/joint_states and /flexbeam/joint_commands), a controller manager
with config/ros2_controllers.yaml and the robot description of
urdf/flexbeam.ros2_control.xacro (standalone), robot_state_publisher, and
spawns joint_state_broadcaster and the controller of the chosen interface:
joint_trajectory_controller (position; it serves
/joint_trajectory_controller/follow_joint_trajectory for MoveIt, so the
simulator's own action is off), hub_velocity_controller (velocity) or
hub_effort_controller (effort).

Needs ros-jazzy-ros2-control, ros-jazzy-ros2-controllers,
ros-jazzy-topic-based-ros2-control and ros-jazzy-xacro; without them it
says which is missing and exits 1.  Without ros2_control, the simulator
serves the FollowJointTrajectory action itself:
python -m flexbeam_sim.tools.jtc_example.
"""
import importlib.util
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.actions import OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


class MissingPackages(RuntimeError):
    """What ros2_control needs is not installed; launch exits 1 with this text."""


CONTROLLERS = {'position': 'joint_trajectory_controller',
               'velocity': 'hub_velocity_controller',
               'effort': 'hub_effort_controller'}
NEEDED = ('controller_manager', 'topic_based_ros2_control', 'joint_trajectory_controller',
          'robot_state_publisher', 'xacro')


def _missing():
    from ament_index_python.packages import get_package_share_directory
    from ament_index_python.packages import PackageNotFoundError
    missing = []
    for package in NEEDED:
        try:
            get_package_share_directory(package)
        except PackageNotFoundError:
            missing.append(package)
    if importlib.util.find_spec('xacro') is None and 'xacro' not in missing:
        missing.append('xacro')
    return missing


def _nodes(context):
    missing = _missing()
    if missing:     # an exception is the one way launch turns into exit status 1
        raise MissingPackages('ros2_control.launch.py needs ' + ', '.join(missing)
                              + ' (apt install ros-jazzy-ros2-control ros-jazzy-ros2-controllers '
                              'ros-jazzy-topic-based-ros2-control ros-jazzy-xacro)')
    import xacro
    from ament_index_python.packages import get_package_share_directory
    share = get_package_share_directory('flexbeam_sim')
    interface = LaunchConfiguration('command_interface').perform(context)
    if interface not in CONTROLLERS:
        raise ValueError(f'command_interface must be one of {", ".join(CONTROLLERS)}, '
                         f'not {interface!r}')
    description = xacro.process_file(
        os.path.join(share, 'urdf', 'flexbeam.ros2_control.xacro'),
        mappings={'standalone': 'true', 'command_interface': interface}).toxml()
    controllers = os.path.join(share, 'config', 'ros2_controllers.yaml')
    return [
        Node(package='flexbeam_sim', executable='sim', namespace='flexbeam', output='screen',
             parameters=[{'trajectory_controller': ''}]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             parameters=[{'robot_description': description}]),
        Node(package='controller_manager', executable='ros2_control_node', output='screen',
             parameters=[{'robot_description': description}, controllers]),
        Node(package='controller_manager', executable='spawner',
             arguments=['joint_state_broadcaster', CONTROLLERS[interface]]),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('command_interface', default_value='position',
                              description='the hub command interface: position (JTC), '
                                          'velocity or effort (forward controllers)'),
        OpaqueFunction(function=_nodes),
    ])
