"""
The example controller: a PD law on the hub angle with tip-deflection feedback.

    torque = kp (target_angle - angle) - kd rate + tip_gain tip_deflection

clipped to +-max_torque, sent on ``hub/cmd_torque`` (std_msgs/Float64, N m)
once for every state the simulator publishes: it waits until it has both a
new ``joint_states`` (angle, rate) and a new ``tip/deflection`` since its
last command, so against a `sim` node in lockstep each control period gets
exactly one command computed from that period's state, and the loop is
deterministic at any speed:

    ros2 run flexbeam_sim sim --ros-args -p lockstep:=true -p real_time_factor:=0.0
    ros2 run flexbeam_sim pd_controller --ros-args -p target_angle:=0.5

(add ``-p publish_rate:=1000.0`` to the simulator for a 1 kHz loop).

The default gains turn the thesis arm to the target in a few seconds, with
a loop bandwidth below the beam's first mode; the tip feedback lowers the
peak deflection of that manoeuvre (docs/realtime.md).
"""
from __future__ import annotations

from dataclasses import dataclass
import sys

from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.answers import AnswerPublisher
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.nodes.spinning import init_stoppable
from flexbeam_sim.nodes.spinning import spin_node
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

PARAMETERS = {
    'target_angle': (0.5, _describe('Hub angle to turn to, rad.', floating=(-100.0, 100.0))),
    'kp': (0.044, _describe('Angle gain, N m / rad.', floating=(0.0, 1e3))),
    'kd': (0.031, _describe('Rate gain, N m s / rad.', floating=(0.0, 1e3))),
    'tip_gain': (0.5, _describe('Tip-deflection gain, N m / m.', floating=(-1e3, 1e3))),
    'max_torque': (0.015, _describe('Largest torque sent, N m; keep it within the '
                                    "simulator's max_torque (its start-up log gives the one "
                                    'it derived from the scene).', floating=(0.0, 1e4))),
}


@dataclass(frozen=True)
class PDLaw:
    """The control law, without ROS."""

    target_angle: float
    kp: float
    kd: float
    tip_gain: float
    max_torque: float

    def torque(self, angle: float, rate: float, tip_deflection: float) -> float:
        torque = (self.kp * (self.target_angle - angle) - self.kd * rate
                  + self.tip_gain * tip_deflection)
        return max(-self.max_torque, min(self.max_torque, torque))


class PDController(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('pd_controller', **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self.law = PDLaw(**{name: self.get_parameter(name).value for name in PARAMETERS})
        self._joint = None          # (angle, rate) of the newest state not yet answered
        self._tip = None            # newest tip deflection not yet answered
        self.commands = 0
        # subscriptions first: a simulator in lockstep starts once it sees them and the publisher.
        # Raw: it reads the hub joint off the bytes and sends bytes, for it is in the loop's
        # every round trip, where rclpy's message objects cost more than the law
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, 10, raw=True)
        self.create_subscription(Float64, 'tip/deflection', self._on_tip, 10, raw=True)
        # held until the simulator can hear it (nodes/answers.py)
        self._command = AnswerPublisher(self, Float64, 'hub/cmd_torque')

    def _on_joint_states(self, data: bytes) -> None:
        joint = messages.first_joint(data)
        if joint is not None:
            self._joint = joint
            self._answer()

    def _on_tip(self, data: bytes) -> None:
        self._tip = messages.float64_value(data)
        self._answer()

    def _answer(self) -> None:
        if self._joint is None or self._tip is None:
            return
        angle, rate = self._joint
        self._command.publish(messages.float64(self.law.torque(angle, rate, self._tip)))
        self.commands += 1
        self._joint = self._tip = None


def main(args=None) -> int:
    """Run `pd_controller [--ros-args ...]` until Ctrl-C or SIGTERM."""
    # as `sim` does: the events executor answers each state as it arrives
    stop = init_stoppable(args)
    spin_node(PDController(), stop)
    return 0


if __name__ == '__main__':
    sys.exit(main())
