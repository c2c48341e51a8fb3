"""
The thesis maneuver in a ROS 2 workspace: the simulator, recording, and the trajectory node.

    ros2 launch flexbeam_sim thesis.launch.py [scene:=scenes/fast_spin.yaml] [record:=run.mcap]
                                              [linger:=1.0] [rviz:=true]

The trajectory node asks the simulator for its model, plans the pulse that
leaves the first mode at rest in it, sends it and waits until the maneuver
has run on the simulation clock.  The launch then lets the beam ring for
`linger` seconds and shuts down by itself with exit status 0.

It fails (exit status 1, with the reason) as soon as the simulator exits
on its own, for example because the record file exists, or when the
trajectory node fails (no simulator, a refused plan).  rviz:=true starts
RViz 2 with the package's config/rviz/flexbeam.rviz when RViz 2 is
installed, and says so when it is not.
"""
import os
import shutil

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.actions import EmitEvent
from launch.actions import LogInfo
from launch.actions import OpaqueFunction
from launch.actions import RegisterEventHandler
from launch.actions import TimerAction
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown as ShutdownEvent
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


class ProcessFailed(RuntimeError):
    """A node the launch depends on exited with a failure; launch returns 1."""


def _on_simulator_exit(event, context):
    # A simulator that stops by itself leaves nothing to run: end the launch,
    # and fail it (an exception is the one way launch turns into exit status 1).
    if context.is_shutdown:
        return None
    if event.returncode != 0:
        raise ProcessFailed(f'the simulator exited with status {event.returncode} '
                            '(its log above says why); stopping the launch')
    return [EmitEvent(event=ShutdownEvent(reason='the simulator exited'))]


def _on_trajectory_exit(event, context):
    if context.is_shutdown:
        return None
    if event.returncode != 0:
        raise ProcessFailed(f'the trajectory node exited with status {event.returncode} '
                            '(its log above says why); stopping the launch')
    linger = float(LaunchConfiguration('linger').perform(context))
    return [TimerAction(period=linger, actions=[
        EmitEvent(event=ShutdownEvent(reason='the maneuver is done'))])]


def _rviz(context):
    if LaunchConfiguration('rviz').perform(context).lower() not in ('true', '1', 'yes'):
        return []
    if shutil.which('rviz2') is None and not _has_package('rviz2'):
        return [LogInfo(msg='rviz:=true, but RViz 2 is not installed here (on Ubuntu: '
                            'sudo apt install ros-jazzy-rviz2); running without it')]
    from ament_index_python.packages import get_package_share_directory
    config = os.path.join(get_package_share_directory('flexbeam_sim'),
                          'config', 'rviz', 'flexbeam.rviz')
    return [Node(package='rviz2', executable='rviz2', name='rviz', output='screen',
                 arguments=['-d', config])]


def _has_package(name):
    from ament_index_python.packages import PackageNotFoundError
    from ament_index_python.packages import get_package_prefix
    try:
        get_package_prefix(name)
    except PackageNotFoundError:
        return False
    return True


def generate_launch_description():
    scene = LaunchConfiguration('scene')
    record = LaunchConfiguration('record')
    sim = Node(package='flexbeam_sim', executable='sim', name='sim', output='screen',
               parameters=[{'scene': scene, 'record': record}])
    trajectory = Node(package='flexbeam_sim', executable='trajectory', name='trajectory',
                      output='screen',
                      parameters=[{'scene': scene, 'wait_until_done': True,
                                   'use_sim_time': True}])
    return LaunchDescription([
        DeclareLaunchArgument('scene', default_value='beam_thesis.yaml',
                              description='scene file (a path, or a name in the package config/)'),
        DeclareLaunchArgument('record', default_value='',
                              description='MCAP file to record to; empty = off'),
        DeclareLaunchArgument('linger', default_value='1.0',
                              description='wall seconds to keep simulating after the maneuver'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='start RViz 2 with config/rviz/flexbeam.rviz'),
        RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=_on_simulator_exit)),
        RegisterEventHandler(OnProcessExit(target_action=trajectory,
                                           on_exit=_on_trajectory_exit)),
        sim,
        # give the simulator a moment to come up; the trajectory node also waits for it
        TimerAction(period=1.0, actions=[trajectory]),
        OpaqueFunction(function=_rviz),
    ])
