"""
The command subscriptions' view of their publishers (nodes/intake.py), fed matched events by hand.

The middleware sums a matched status's changes until the executor takes
the event, so one event can carry a controller that left and one that
came; the departure must still be heard, or the simulator in lockstep
waits for the answer to a state it offered to the one that left.
"""
from types import SimpleNamespace

from flexbeam_sim.nodes.intake import IntakeWatch
import pytest

TOPIC = 'hub/cmd_torque'


def _matched(current, total):
    # the fields of rmw_matched_status_t that the watch reads; the changes are left out
    # on purpose: they are what one event may sum to zero
    return SimpleNamespace(current_count=current, total_count=total)


@pytest.mark.parametrize('events, left', [
    ([(1, 1)], [0]),                      # a controller came
    ([(1, 1), (0, 1)], [0, 1]),           # ... and went
    ([(1, 1), (0, 1), (1, 2)], [0, 1, 0]),    # another came after
    ([(1, 1), (1, 2)], [0, 1]),           # it went and another came before the event was taken
    ([(2, 2), (0, 2)], [0, 2]),           # two at once, then both gone
    ([(1, 1), (3, 3)], [0, 0]),           # two more came, none went
    ([(1, 1), (2, 3)], [0, 1]),           # two came and one went, in one event
], ids=['came', 'went', 'came-again', 'went-and-came-in-one-event', 'two', 'more',
        'two-came-one-went'])
def test_a_departure_is_heard_even_when_one_event_sums_it_away(events, left):
    watch = IntakeWatch()
    heard = []
    on_matched = watch.callbacks(TOPIC, matched=heard.append).matched
    for current, total in events:
        on_matched(_matched(current, total))
    assert heard == left
