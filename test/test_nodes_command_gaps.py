"""
The sim node counts the commands a flood loses, by the publisher's sequence numbers (issue 28.10).

The node runs as `ros2 run` runs it (its own process); the floods come from
this process.  Every command a publisher sent is either accepted by the node
or counted missed in its diagnostics (`missed on <topic>`), also those the
publisher's own queue dropped, which never reach the node's middleware.
"""
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from rclpy.node import Node
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from ros_harness import wait_for

HANG_GUARD = 60.0    # wall s after which the node is taken to hang: a guard, not a speed bound
FLOOD = 3000         # commands back to back


class FloodedSim:
    """The sim node in a process of its own, a command publisher and its diagnostics here."""

    def __init__(self, context, domain, qos, topic='hub/cmd_velocity'):
        from diagnostic_msgs.msg import DiagnosticArray
        from ros_harness import Spinner
        from ros_harness import unique_namespace
        from std_msgs.msg import Float64
        self.Float64, self.topic = Float64, topic
        ns = unique_namespace('gaps')
        env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONPATH': os.pathsep.join(
            [str(Path(__file__).resolve().parents[1]), os.environ.get('PYTHONPATH', '')])}
        self.sim = subprocess.Popen(
            [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args',
             '-r', f'__ns:={ns}', '-p', 'diagnostics_period:=0.2'],
            env=env, start_new_session=True, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        self.node = Node('flood', context=context, namespace=ns)
        self.seen = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)
        self.publisher = self.node.create_publisher(Float64, topic, qos)
        self.spinner = Spinner(context, self.node)
        self.sent = 0
        wait_for(lambda: 'accepted commands' in self.seen
                 and self.publisher.get_subscription_count(), timeout=HANG_GUARD,
                 what='the simulator')
        # the first command the node takes is the baseline of the count
        self.publish(1)
        wait_for(lambda: self.accepted() >= 1, timeout=HANG_GUARD, what='the first command')

    def _on_diagnostics(self, msg):
        # one report's values at a time: accepted and missed are read from the same one
        self.seen = {kv.key: kv.value for status in msg.status for kv in status.values}

    def publish(self, count):
        for _ in range(count):
            self.publisher.publish(self.Float64(data=0.0))
        self.sent += count

    def accepted(self):
        seen = self.seen
        return int(seen['accepted commands']) + int(seen['refused commands'])

    def missed(self):
        return int(self.seen[f'missed on {self.topic}'])

    def settled(self):
        """Wait until every command sent is accepted or counted missed; return both."""
        # what a flood lost after its last delivered message shows at the next one
        time.sleep(0.5)
        self.publish(1)
        wait_for(lambda: self.accepted() + self.missed() >= self.sent, timeout=HANG_GUARD,
                 what=f'{self.sent} commands accepted or counted missed')
        time.sleep(0.5)     # a count that went past what was sent would show now
        seen = self.seen
        return int(seen['accepted commands']) + int(seen['refused commands']), \
            int(seen[f'missed on {self.topic}'])

    def close(self):
        os.killpg(self.sim.pid, signal.SIGINT)
        try:
            self.sim.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(self.sim.pid, signal.SIGKILL)
            self.sim.wait()
        self.spinner.stop()
        self.node.destroy_node()


@pytest.fixture
def flooded(ros):
    context, domain = ros
    made = []

    def make(qos):
        made.append(FloodedSim(context, domain, qos))
        return made[-1]
    yield make
    for sim in made:
        sim.close()


def test_a_publisher_that_cannot_drop_has_every_command_accepted_or_counted(flooded):
    # a reliable queue deeper than the flood: the publisher drops nothing, so what the
    # node did not take was lost on its side (its own queue of 1000), and counted
    sim = flooded(QoSProfile(depth=FLOOD + 10, history=HistoryPolicy.KEEP_LAST))
    sim.publish(FLOOD)
    accepted, missed = sim.settled()
    assert accepted + missed == sim.sent == FLOOD + 2, (accepted, missed)


def test_a_flood_the_publishers_queue_drops_is_counted_exactly(flooded):
    # depth 1, back to back: the publisher's own queue overwrites what the node has not
    # yet taken (the lost-without-a-trace case); the count is exact
    sim = flooded(QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST))
    for _ in range(5):      # a flood the node keeps up with drops nothing: try again
        sim.publish(FLOOD)
        accepted, missed = sim.settled()
        assert accepted + missed == sim.sent, (accepted, missed, sim.sent)
        if missed:
            break
    assert missed > 0, f'no flood of {FLOOD} dropped anything in five: nothing tested'
    assert missed == sim.sent - accepted


def test_a_command_that_fails_is_logged_and_the_intake_goes_on(make_sim, monkeypatch):
    # the intake's thread would end without a word on an exception (a defect, not a refusal)
    from flexbeam_sim.nodes.sim_node import SimNode
    from std_msgs.msg import Float64
    failing = SimNode._on_cmd_torque

    def fails(self, msg):
        if msg.data == 0.0125:
            raise RuntimeError('a defect in the handler')
        failing(self, msg)
    monkeypatch.setattr(SimNode, '_on_cmd_torque', fails)
    sim = make_sim()
    errors, log = [], sim.node._commands._log

    class Recorded:

        def __getattr__(self, name):
            return getattr(log, name)

        def error(self, text):
            errors.append(text)
            log.error(text)
    sim.node._commands._log = Recorded()
    sim.cmd_torque.publish(Float64(data=0.0125))
    wait_for(lambda: errors, timeout=HANG_GUARD, what='the failure logged')
    assert 'hub/cmd_torque: a command failed' in errors[0]
    assert 'RuntimeError: a defect in the handler' in errors[0]
    sim.cmd_velocity.publish(Float64(data=0.1))
    sim.wait_commands(accepted=1)       # taken after the failure, which counted nothing
