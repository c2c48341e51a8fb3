"""
How the example controllers send their answers: held until the simulator can hear them.

A controller matches the simulator's state publishers and its own command
publisher separately, each side when the other's announcement comes, so
the state can arrive, and the answer be computed, while the command
publisher has no subscriber yet.  An answer published then is lost for
good (a volatile subscription matched later does not get it), and a
simulator in lockstep waits for it forever (docs/realtime.md, "Lockstep").
"""
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node


class AnswerPublisher:
    """A publisher whose message waits, while it has no subscriber, for the first one."""

    def __init__(self, node: Node, msg_type, topic: str, depth: int = 10):
        self._publisher = node.create_publisher(
            msg_type, topic, depth,
            event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self._unsent = None     # the newest answer computed before anyone could hear it

    def publish(self, msg) -> None:
        """Publish `msg` (a message or CDR bytes), or hold it until a subscriber matches."""
        if self._publisher.get_subscription_count() == 0:
            self._unsent = msg
            return
        self._publisher.publish(msg)

    def _on_matched(self, info) -> None:
        if info.current_count > 0 and self._unsent is not None:
            msg, self._unsent = self._unsent, None
            self._publisher.publish(msg)
