r"""
An example controller that beats PD: LQR with an observer (planning/lqr.py) on ``hub/cmd_torque``.

Designed at start-up on the reduced modal model of `scene` (the one the
simulator runs) for the control period 1 / `control_rate` (the simulator's
`publish_rate`), with `design_for(scene)` as in process and in the
Gymnasium policy (the scene's sensors set the observer's sample period and
delay, at the simulator's default time_step of 1 ms), it tracks a
rest-to-rest reference to `target_angle` over `duration` s from its first
state, and sends one torque for every state the
simulator publishes, from the measured hub angle and tip deflection (it
answers once it has a new ``joint_states`` and a new ``tip/deflection``, as
pd_controller does, so the loop is deterministic in lockstep):

    ros2 run flexbeam_sim sim --ros-args -p lockstep:=true -p real_time_factor:=0.0 \\
        -p publish_rate:=1000.0
    ros2 run flexbeam_sim lqr_controller --ros-args -p control_rate:=1000.0 -p target_angle:=1.5708

The comparison with PD and ZVD shaping: docs/controllers.md.
"""
from __future__ import annotations

from dataclasses import replace
import sys

from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes.answers import AnswerPublisher
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.nodes.spinning import init_stoppable
from flexbeam_sim.nodes.spinning import spin_node
from flexbeam_sim.planning.lqr import design_for
from flexbeam_sim.planning.lqr import LQRLaw
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

PARAMETERS = {
    'scene': ('scenes/thesis.yaml', _describe("Scene the law is designed on (the simulator's).",
                                              read_only=True)),
    'control_rate': (100.0, _describe("Control rate, Hz: the simulator's publish_rate.",
                                      floating=(0.01, 100000.0), read_only=True)),
    'target_angle': (1.5707963267948966, _describe('Hub angle to turn to, rad.',
                                                   floating=(-100.0, 100.0), read_only=True)),
    'duration': (3.0, _describe('Length of the reference maneuver, s; 0 = a step.',
                                floating=(0.0, 1e4), read_only=True)),
    'max_torque': (0.015, _describe('Largest torque sent, N m.', floating=(0.0, 1e4),
                                    read_only=True)),
}


class LQRController(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('lqr_controller', **kwargs)
        values = {}
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
            values[name] = self.get_parameter(name).value
        scene = load_scene(values['scene'])
        self.law = LQRLaw(scene, 1.0 / values['control_rate'], values['target_angle'],
                          values['duration'],
                          replace(design_for(scene), max_torque=values['max_torque']))
        self._angle = self._tip = None      # newest measurements not yet answered
        self.commands = 0
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, 10)
        self.create_subscription(Float64, 'tip/deflection', self._on_tip, 10)
        # held until the simulator can hear it (nodes/answers.py)
        self._command = AnswerPublisher(self, Float64, 'hub/cmd_torque')

    def _on_joint_states(self, msg: JointState) -> None:
        if msg.position:
            if self.commands == 0 and self._angle is None:
                self.law.reset(msg.position[0])      # the reference starts where the hub is
            self._angle = msg.position[0]
            self._answer()

    def _on_tip(self, msg: Float64) -> None:
        self._tip = msg.data
        self._answer()

    def _answer(self) -> None:
        if self._angle is None or self._tip is None:
            return
        self._command.publish(Float64(data=self.law.torque(self._angle, self._tip)))
        self.commands += 1
        self._angle = self._tip = None


def main(args=None) -> int:
    """Run `lqr_controller [--ros-args ...]` until Ctrl-C or SIGTERM."""
    stop = init_stoppable(args)
    spin_node(LQRController(), stop)
    return 0


if __name__ == '__main__':
    sys.exit(main())
