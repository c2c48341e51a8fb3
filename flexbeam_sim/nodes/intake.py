"""
What the `sim` node's command subscriptions hear of their peers, for diagnostics.

A publisher whose QoS does not match a subscription (a best-effort
publisher to a reliable subscription) delivers nothing, and rclpy only
logs a warning once; a message the middleware drops for a full queue is
gone without a word.  `IntakeWatch` gives each command subscription event
callbacks that count both, and `status()` reports them as WARN in the
node's diagnostics, naming the topic and the policy.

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

COMMAND_DEPTH = 1000


class IntakeWatch:
    """Counts incompatible-QoS peers and lost messages per command topic."""

    def __init__(self):
        self.incompatible = {}    # topic -> (count, last policy name)
        self.lost = {}            # topic -> messages lost
        self._reported = (0, 0)

    def callbacks(self, topic: str, matched=None) -> SubscriptionEventCallbacks:
        """Give the event callbacks of one subscription; `matched(info)` hears its peers."""
        return SubscriptionEventCallbacks(
            incompatible_qos=lambda info: self._on_incompatible(topic, info),
            message_lost=lambda info: self._on_lost(topic, info), matched=matched)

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
                    for t, (n, policy) in sorted(self.incompatible.items())]
        problems += [f'{n} message(s) lost on {t}' for t, n in sorted(self.lost.items()) if n]
        if problems:
            return Status('commands', WARN, '; '.join(problems), values)
        return Status('commands', OK, 'all command publishers compatible, none lost', values)
