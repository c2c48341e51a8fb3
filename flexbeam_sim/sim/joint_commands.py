"""
ros2_control's commands as topic_based_ros2_control's TopicBasedSystem sends them, without ROS.

TopicBasedSystem (PickNikRobotics/topic_based_ros2_control) publishes a
sensor_msgs/JointState on its ``joint_commands_topic`` at every write() of
the controller manager (its update_rate), QoS depth 1, reliable: ``name``
holds every joint of the ros2_control block, ``header.stamp`` its own
(wall) clock, and ``position``, ``velocity`` and ``effort`` one value per
joint that declares that command interface, all of them in every message
(whichever controller claims one).  It skips a write when the sum over
joints of |position state - position command| is at most
``trigger_joint_command_threshold`` (default 1e-5), which looks at
positions only: with a velocity or effort interface and the hub at rest
at its command it would never send, so the shipped block sets it to -1.

So the hub takes one message as one command, by the one field it fills
(urdf/flexbeam.ros2_control.xacro declares one command interface, chosen
by its ``command_interface`` argument; a message with several filled is
refused, since the unclaimed ones hold stale values):

- ``velocity``: the hub rate command (as hub/cmd_velocity);
- ``effort``: the hub torque command (as hub/cmd_torque);
- ``position``: a velocity command toward it, as gz_ros2_control does for a
  position interface (gz_system.cpp): rate = position_proportional_gain *
  (setpoint - angle) * control rate, with the control rate the node's
  publish_rate.  With the gain 1 the hub reaches each setpoint at the end
  of the period, as JTC (which commands the sample one period ahead)
  expects; Gazebo's default gain 0.1 would lag ten periods.  A held rate,
  not a servo of its own: the controller's next command closes the loop.

The result goes through the engine's checks like any velocity or torque
command, so the same limits apply.
"""
from __future__ import annotations

from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import HUB_JOINT
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import VELOCITY

FIELDS = ('position', 'velocity', 'effort')


def convert(names, position, velocity, effort, hub_angle: float, gain: float,
            control_rate: float) -> tuple[str, float]:
    """Return (kind, value) for the engine, or raise CommandRefused saying why."""
    names = list(names)
    if HUB_JOINT not in names:
        raise CommandRefused(f"joint command names no joint '{HUB_JOINT}' "
                             f"(names: {', '.join(repr(n[:40]) for n in names[:5])})")
    columns = dict(zip(FIELDS, (position, velocity, effort)))
    filled = [f for f in FIELDS if len(columns[f])]
    if len(filled) != 1:
        raise CommandRefused(
            f"joint command fills {', '.join(filled) if filled else 'none'} of position, "
            'velocity and effort; one is taken: declare one command interface on the hub '
            '(the command_interface argument of urdf/flexbeam.ros2_control.xacro)')
    field = filled[0]
    values = columns[field]
    if len(values) != len(names):
        raise CommandRefused(f'joint command {field} has {len(values)} values for '
                             f'{len(names)} joints (one per joint is needed to find the hub)')
    value = float(values[names.index(HUB_JOINT)])
    if field == 'velocity':
        return VELOCITY, value
    if field == 'effort':
        return TORQUE, value
    return VELOCITY, gain * (value - hub_angle) * control_rate
