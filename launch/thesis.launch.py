"""The thesis maneuver in a ROS 2 workspace: the simulator, recording, and the trajectory node.

    ros2 launch flexbeam_sim thesis.launch.py [scene:=scenes/fast_spin.yaml] [record:=run.mcap]

The trajectory node asks the simulator for its model and plans the pulse
that leaves the first mode at rest in it.  (launch_ros is not installable
on the machine this package is developed on, so this file is exercised
only by a syntax check there; the same run without launch is
`python -m flexbeam_sim.tools.demo`.)
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.actions import TimerAction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    scene = LaunchConfiguration('scene')
    record = LaunchConfiguration('record')
    return LaunchDescription([
        DeclareLaunchArgument('scene', default_value='beam_thesis.yaml',
                              description='scene file (a path, or a name in the package config/)'),
        DeclareLaunchArgument('record', default_value='',
                              description='MCAP file to record to; empty = off'),
        Node(package='flexbeam_sim', executable='sim', name='sim', output='screen',
             parameters=[{'scene': scene, 'record': record}]),
        # give the simulator a moment to come up; the trajectory node also waits for it
        TimerAction(period=1.0, actions=[
            Node(package='flexbeam_sim', executable='trajectory', name='trajectory', output='screen',
                 parameters=[{'scene': scene}]),
        ]),
    ])
