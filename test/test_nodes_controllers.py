"""
The example controllers' answer reaches the simulator though computed before they matched it.

A controller matches the simulator's state publishers and its own command
publisher separately, each side when the other's announcement comes; on a
loaded machine the state can arrive, and the answer be computed, while the
command publisher has no subscriber yet.  Published then, the answer is
lost for good (a volatile subscription matched later does not get it) and
a lockstep simulator waits for it forever.  Here the state is handed to the
controller in process and the command subscription made only afterwards.
"""
from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.lqr_controller import LQRController
from flexbeam_sim.nodes.pd_controller import PDController
import pytest
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from ros_harness import ros_context
from ros_harness import Spinner
from ros_harness import unique_namespace
from ros_harness import wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

STATE = messages.joint_state(0, 0.1, 0.2, 0.0)     # hub at 0.1 rad, 0.2 rad/s, at t = 0


def _hand_state(controller):
    if isinstance(controller, PDController):
        controller._on_joint_states(STATE)
        controller._on_tip(messages.float64(0.001))
    else:
        controller._on_joint_states(deserialize_message(STATE, JointState))
        controller._on_tip(Float64(data=0.001))


@pytest.mark.parametrize('make', [PDController, LQRController], ids=['pd', 'lqr'])
def test_an_answer_computed_before_the_simulator_listens_reaches_it(make):
    ns = unique_namespace('answer')
    with ros_context() as (context, _):
        controller = make(context=context, namespace=ns)
        listener = Node('simulator_stand_in', context=context, namespace=ns)
        spinner = None
        try:
            _hand_state(controller)
            assert controller.commands == 1     # computed, with nobody to hear it yet
            heard = []
            listener.create_subscription(Float64, 'hub/cmd_torque', heard.append, 10)
            spinner = Spinner(context, controller, listener)
            wait_for(lambda: heard, timeout=20, what='the answer at the subscription')
            assert len(heard) == 1
        finally:
            if spinner is not None:
                spinner.stop()
            listener.destroy_node()
            controller.destroy_node()
