"""
The thesis maneuver in a ROS 2 workspace: the simulator, recording, and the trajectory node.

    ros2 launch flexbeam_sim thesis.launch.py [scene:=scenes/fast_spin.yaml] [record:=run.mcap]
        [linger:=1.0] [rviz:=true] [namespace:=arm1] [use_sim_time:=true]
        [shape:=smoothed] [mode:=2] [angle:=1.0] [robust:=true] [beam_segments:=10]

The trajectory node asks the simulator for its model, plans the pulse that
leaves the `mode` at rest in it (`shape`, `robust`: the trajectory node's
parameters; empty = its default), turns the hub by `angle`, sends it and
waits until the maneuver has run on the simulation clock.  The launch then
lets the beam ring for `linger` seconds and shuts down by itself with exit
status 0; Ctrl-C stops it early, also with status 0.

Every node starts in `namespace` with `use_sim_time`.  robot_state_publisher
gets the URDF the simulator publishes (the same scene and beam_segments,
sim/description.py) and turns joint_states into TF; where it is not
installed the launch says so in one line and goes on.

It fails (exit status 1, with the reason) as soon as the simulator exits
on its own, for example because the record file exists, or when the
trajectory node fails (no simulator, a refused plan).  rviz:=true starts
RViz 2 with the package's config/rviz/flexbeam.rviz when RViz 2 is
installed, and says so when it is not.
"""
import os
import shutil
import signal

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


# How a node ends when Ctrl-C reaches it before the launch has shut down (a
# terminal signals every process at once): nodes/entry.py's status, or the signal.
INTERRUPTED = (130, -signal.SIGINT, -signal.SIGTERM)


def _on_simulator_exit(event, context):
    # A simulator that stops by itself leaves nothing to run: end the launch,
    # and fail it (an exception is the one way launch turns into exit status 1).
    if context.is_shutdown:
        return None
    if event.returncode in INTERRUPTED:
        return [EmitEvent(event=ShutdownEvent(reason='the simulator was interrupted'))]
    if event.returncode != 0:
        raise ProcessFailed(f'the simulator exited with status {event.returncode} '
                            '(its log above says why); stopping the launch')
    return [EmitEvent(event=ShutdownEvent(reason='the simulator exited'))]


def _on_trajectory_exit(event, context):
    if context.is_shutdown:
        return None
    if event.returncode in INTERRUPTED:
        return [EmitEvent(event=ShutdownEvent(reason='the trajectory node was interrupted'))]
    if event.returncode != 0:
        raise ProcessFailed(f'the trajectory node exited with status {event.returncode} '
                            '(its log above says why); stopping the launch')
    linger = float(LaunchConfiguration('linger').perform(context))
    return [TimerAction(period=linger, actions=[
        EmitEvent(event=ShutdownEvent(reason='the maneuver is done'))])]


TRUE = ('true', '1', 'yes')
# the trajectory node's parameters a launch argument sets, and how its text becomes the value
MANEUVER = {'shape': str, 'mode': int, 'angle': float,
            'robust': lambda text: text.lower() in TRUE}


def _arg(context, name):
    return LaunchConfiguration(name).perform(context)


def _nodes(context):
    """Start the simulator, the trajectory node and robot_state_publisher, typed parameters."""
    namespace = _arg(context, 'namespace')
    sim_time = _arg(context, 'use_sim_time').lower() in TRUE
    scene = _arg(context, 'scene')
    segments = int(_arg(context, 'beam_segments'))
    sim = Node(package='flexbeam_sim', executable='sim', name='sim', output='screen',
               namespace=namespace,
               parameters=[{'scene': scene, 'record': _arg(context, 'record'),
                            'beam_segments': segments, 'use_sim_time': sim_time}])
    maneuver = _maneuver(context)
    trajectory = Node(package='flexbeam_sim', executable='trajectory', name='trajectory',
                      output='screen', namespace=namespace,
                      parameters=[{'scene': scene, 'wait_until_done': True,
                                   'use_sim_time': sim_time, **maneuver}])
    actions = [
        RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=_on_simulator_exit)),
        RegisterEventHandler(OnProcessExit(target_action=trajectory,
                                           on_exit=_on_trajectory_exit)),
        sim,
        # give the simulator a moment to come up; the trajectory node also waits for it
        TimerAction(period=1.0, actions=[trajectory]),
        *_state_publisher(scene, segments, namespace, sim_time),
        *_rviz(context, namespace, sim_time)]
    return actions


def _maneuver(context):
    values = {}
    for name, kind in MANEUVER.items():
        text = _arg(context, name)
        if text == '':
            continue
        try:
            values[name] = kind(text)
        except ValueError:
            raise ProcessFailed(f'{name}:={text} is not a {kind.__name__}') from None
    return values


def _state_publisher(scene, segments, namespace, sim_time):
    if not _has_package('robot_state_publisher'):
        return [LogInfo(msg='robot_state_publisher is not installed here (on Ubuntu: sudo apt '
                            'install ros-jazzy-robot-state-publisher): no TF; the simulator '
                            'still publishes robot_description and joint_states')]
    from flexbeam_sim.model.scene import load_scene
    from flexbeam_sim.sim.description import robot_description
    return [Node(package='robot_state_publisher', executable='robot_state_publisher',
                 name='robot_state_publisher', output='screen', namespace=namespace,
                 parameters=[{'robot_description': robot_description(load_scene(scene), segments),
                              'use_sim_time': sim_time}])]


def _rviz(context, namespace, sim_time):
    if _arg(context, 'rviz').lower() not in TRUE:
        return []
    if shutil.which('rviz2') is None and not _has_package('rviz2'):
        return [LogInfo(msg='rviz:=true, but RViz 2 is not installed here (on Ubuntu: '
                            'sudo apt install ros-jazzy-rviz2); running without it')]
    from ament_index_python.packages import get_package_share_directory
    config = os.path.join(get_package_share_directory('flexbeam_sim'),
                          'config', 'rviz', 'flexbeam.rviz')
    return [Node(package='rviz2', executable='rviz2', name='rviz', output='screen',
                 namespace=namespace, arguments=['-d', config],
                 parameters=[{'use_sim_time': sim_time}])]


def _has_package(name):
    from ament_index_python.packages import PackageNotFoundError
    from ament_index_python.packages import get_package_prefix
    try:
        get_package_prefix(name)
    except PackageNotFoundError:
        return False
    return True


# name, default, description: one row a launch argument
ARGUMENTS = [
    ('scene', 'beam_thesis.yaml',
     'scene file (a path, or a name in the package config/)'),
    ('record', '',
     'MCAP file to record to; empty = off'),
    ('linger', '1.0',
     'wall seconds to keep simulating after the maneuver'),
    ('rviz', 'false',
     'start RViz 2 with config/rviz/flexbeam.rviz'),
    ('namespace', '',
     'namespace of every node the launch starts'),
    ('use_sim_time', 'true',
     'use_sim_time of every node the launch starts'),
    ('beam_segments', '10',
     'beam pieces in the URDF and joint_states'),
    ('shape', '',
     "pulse shape (the trajectory node's; '' = its default)"),
    ('mode', '',
     "mode left at rest ('' = the trajectory node's)"),
    ('angle', '',
     "hub turn, rad ('' = the trajectory node's default)"),
    ('robust', '',
     "plan the robust shape ('' = the trajectory node's)"),
]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=description)
         for name, default, description in ARGUMENTS]
        + [OpaqueFunction(function=_nodes)])
