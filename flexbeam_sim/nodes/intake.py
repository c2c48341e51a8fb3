"""
The `sim` node's command subscriptions, and what they hear of their peers.

`CommandIntake` holds the command subscriptions in a node of their own
(`<name>_commands`, in the simulator's context and namespace), spun by a
SingleThreadedExecutor in a thread of its own: rclpy's events executor,
which spins the simulator, cannot call a callback that takes the message
info (SystemError), and the info's publication sequence number is what
shows a message the publisher's own queue dropped.  Each callback drains
its subscription's queue (`take_message` until empty) and hands every
command to the simulator's handler, which takes the simulator's lock.

A publisher whose QoS does not match a subscription (a best-effort
publisher to a reliable subscription) delivers nothing, and rclpy only
logs a warning once; a message dropped for a full queue is gone without a
word.  `IntakeWatch` counts both for each command topic: incompatible
peers and the middleware's message-lost events by event callbacks, and the
messages missed by the gaps in the publishers' sequence numbers
(sim/sequence_gaps.py has the rules); `status()` reports them as WARN in
the node's diagnostics, naming the topic and the policy, while such a
publisher is there (`publishers(topic)`, the graph's QoS of the topic's
publishers, tells).

The subscriptions' queues are COMMAND_DEPTH deep: a controller at 1 kHz
(and bursts of several hundred) fits.
"""
from __future__ import annotations

import threading
import traceback

from flexbeam_sim.nodes.spinning import spin_until
from flexbeam_sim.sim.sequence_gaps import SequenceGaps
from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Status
from flexbeam_sim.sim.status import WARN
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSPolicyKind
from rclpy.qos import ReliabilityPolicy

COMMAND_DEPTH = 1000


class IntakeWatch:
    """Counts incompatible-QoS peers, lost and missed messages per command topic."""

    def __init__(self, topics=(), publishers=None):
        """`publishers(topic)` gives the QoS profiles of the topic's publishers now."""
        self._publishers = publishers
        self.incompatible = {}    # topic -> (count, last policy name)
        self.lost = {}            # topic -> messages lost (the middleware's events)
        self.gaps = {t: SequenceGaps() for t in topics}   # topic -> messages missed
        self._peers = {}          # topic -> publishers matched now
        self._ever = {}           # topic -> publishers matched since the start

    def callbacks(self, topic: str, matched=None) -> SubscriptionEventCallbacks:
        """Give the event callbacks of one subscription; `matched(left)` hears its peers."""
        def on_matched(info):
            left = self.hear_matched(topic, info)
            if topic in self.gaps:
                self.gaps[topic].publishers(info.current_count)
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

    def taken(self, topic: str, info: dict) -> int:
        """Take a message's info (rclpy's dict); return how many messages it shows missed."""
        return self.gaps[topic].taken(info['publication_sequence_number'])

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
        values.update({f'missed on {t}': g.missed if g.supported else 'no sequence numbers'
                       for t, g in sorted(self.gaps.items())})
        problems = [f'{n} publisher(s) on {t} with incompatible QoS ({policy}): they deliver '
                    'nothing (publish reliable)'
                    for t, (n, policy) in sorted(self.incompatible.items())
                    if self._incompatible_now(t, policy)]
        problems += [f'{n} message(s) lost on {t}' for t, n in sorted(self.lost.items()) if n]
        problems += [f"{g.missed} message(s) missed on {t} (gaps in its publisher's sequence "
                     "numbers: dropped in the publisher's queue or ours)"
                     for t, g in sorted(self.gaps.items()) if g.missed]
        if problems:
            return Status('commands', WARN, '; '.join(problems), values)
        return Status('commands', OK, 'all command publishers compatible, none lost', values)


class CommandIntake:
    """
    The command subscriptions in a node and thread of their own (module docstring).

    `table` lists (message type, topic, handler, raw); `matched(info)` hears a
    topic's publishers come and go.  `close()` stops the thread and destroys
    the node, before the simulator's node goes.
    """

    def __init__(self, sim: Node, watch: IntakeWatch, table, matched=None):
        self.watch = watch
        self._log = sim.get_logger()
        # a node-local name rule: it wins over a global `__node:=` given to the simulator
        name = f'{sim.get_name()}_commands'
        self.node = Node(name, namespace=sim.get_namespace(), context=sim.context,
                         cli_args=['--ros-args', '-r', f'__node:={name}'],
                         start_parameter_services=False)
        self._subscriptions = {topic: self._subscribe(msg_type, topic, handler, raw, matched)
                               for msg_type, topic, handler, raw in table}
        self._stop = threading.Event()
        self._wake = self.node.create_guard_condition(lambda: None)
        self.executor = SingleThreadedExecutor(context=sim.context)
        self.executor.add_node(self.node)
        # close() wakes it at once (the guard condition): no need to look often
        self._thread = threading.Thread(target=spin_until, args=(self.executor, self._stop, 1.0),
                                        name=name, daemon=True)
        self._thread.start()

    def _subscribe(self, msg_type, topic, handler, raw, matched):
        subscription = None

        def on_message(msg, info):
            self._take(topic, handler, msg, info)
            while True:     # the executor takes one a wait: the rest of a burst here
                with subscription.handle:
                    taken = subscription.handle.take_message(msg_type, raw)
                if taken is None:
                    return
                self._take(topic, handler, *taken)

        subscription = self.node.create_subscription(
            msg_type, topic, on_message, COMMAND_DEPTH, raw=raw,
            event_callbacks=self.watch.callbacks(topic, matched=matched))
        return subscription

    def publisher_count(self, topic: str) -> int:
        """Count the publishers matched on a command topic as the middleware has them now."""
        return self._subscriptions[topic].get_publisher_count()

    def _take(self, topic, handler, msg, info) -> None:
        if self.watch.taken(topic, info):
            self._log.warning(f'{self.watch.gaps[topic].missed} message(s) missed on {topic} '
                              "(gaps in its publisher's sequence numbers): publish commands "
                              'reliable with a queue deep enough for their bursts',
                              throttle_duration_sec=1.0)
        try:
            handler(msg)
        except Exception:       # a defect: on this thread it would end the intake unseen
            self._log.error(f'{topic}: a command failed: {traceback.format_exc()}')

    def close(self) -> None:
        """Stop taking commands: the thread ends, the node is destroyed."""
        self._stop.set()
        self._wake.trigger()
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
