"""
What the `sim` node's command subscriptions hear of their peers, for diagnostics.

A publisher whose QoS does not match a subscription (a best-effort
publisher to a reliable subscription) delivers nothing, and rclpy only
logs a warning once; a message the middleware drops for a full queue is
gone without a word.  `IntakeWatch` gives each command subscription event
callbacks that count both, and `status()` reports them as WARN in the
node's diagnostics, naming the topic and the policy, while such a
publisher is there (`publishers(topic)`, the graph's QoS of the topic's
publishers, tells).  What a flood loses in the publisher's own queue never
reaches the middleware's events, and the node cannot see it: the
publisher's sequence numbers would show it, but rclpy's events executor
fails on a callback that asks for the message info (SystemError).

The subscriptions' queues are COMMAND_DEPTH deep: the node takes commands
between stepping batches of at most a few tens of milliseconds, so a
controller at 1 kHz (and bursts of several hundred) fits.
"""
from __future__ import annotations

from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Status
from flexbeam_sim.sim.status import WARN
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import QoSPolicyKind
from rclpy.qos import ReliabilityPolicy

COMMAND_DEPTH = 1000


class IntakeWatch:
    """Counts incompatible-QoS peers and lost messages per command topic."""

    def __init__(self, publishers=None):
        """`publishers(topic)` gives the QoS profiles of the topic's publishers now."""
        self._publishers = publishers
        self.incompatible = {}    # topic -> (count, last policy name)
        self.lost = {}            # topic -> messages lost
        self._peers = {}          # topic -> publishers matched now
        self._ever = {}           # topic -> publishers matched since the start

    def callbacks(self, topic: str, matched=None) -> SubscriptionEventCallbacks:
        """Give the event callbacks of one subscription; `matched(left)` hears its peers."""
        def on_matched(info):
            left = self.hear_matched(topic, info)
            if matched is not None:
                matched(left)
        return SubscriptionEventCallbacks(
            incompatible_qos=lambda info: self._on_incompatible(topic, info),
            message_lost=lambda info: self._on_lost(topic, info), matched=on_matched)

    def hear_matched(self, topic: str, info) -> int:
        """
        Take a matched event in; give how many publishers left since the one before.

        Counted from the totals, not `current_count_change`: the middleware
        sums the changes until the event is taken, so a controller that
        left and one that came before the executor took the event show as
        no change at all (and the new one would wait for a state offered to
        the one that left).
        """
        arrived = info.total_count - self._ever.get(topic, 0)
        left = self._peers.get(topic, 0) + arrived - info.current_count
        self._peers[topic], self._ever[topic] = info.current_count, info.total_count
        return left

    def _incompatible_now(self, topic: str, policy: str) -> bool:
        """Tell whether an incompatible publisher is still there (True when it cannot tell)."""
        if self._publishers is None or policy != 'RELIABILITY':
            return True
        return any(q.reliability == ReliabilityPolicy.BEST_EFFORT
                   for q in self._publishers(topic))

    def _on_incompatible(self, topic, info):
        try:
            policy = QoSPolicyKind(info.last_policy_kind).name
        except ValueError:
            policy = str(info.last_policy_kind)
        self.incompatible[topic] = (info.total_count, policy)

    def _on_lost(self, topic, info):
        self.lost[topic] = info.total_count

    def status(self) -> Status:
        """Return WARN while a peer's QoS is incompatible or messages were lost."""
        values = {'queue depth': COMMAND_DEPTH}
        values.update({f'incompatible QoS on {t}': f'{n} ({policy})'
                       for t, (n, policy) in sorted(self.incompatible.items())})
        values.update({f'lost on {t}': n for t, n in sorted(self.lost.items())})
        problems = [f'{n} publisher(s) on {t} with incompatible QoS ({policy}): they deliver '
                    'nothing (publish reliable)'
                    for t, (n, policy) in sorted(self.incompatible.items())
                    if self._incompatible_now(t, policy)]
        problems += [f'{n} message(s) lost on {t}' for t, n in sorted(self.lost.items()) if n]
        if problems:
            return Status('commands', WARN, '; '.join(problems), values)
        return Status('commands', OK, 'all command publishers compatible, none lost', values)
