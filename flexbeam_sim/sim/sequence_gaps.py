"""
Messages a subscription never took, counted from the publisher's sequence numbers.

Every DDS writer numbers its messages 1, 2, 3, ... (the publication
sequence number a reader sees in the message info).  A reader that takes
number 57 after number 50 has missed six: dropped in the publisher's own
queue (a KEEP_LAST writer overwrites what its readers have not taken), in
the reader's, or anywhere between.  `SequenceGaps` counts those gaps for
one topic; it knows nothing of ROS (nodes/intake.py feeds it).

The message info carries no writer id, so numbers from two publishers on
one topic cannot be told apart.  The rules:

- gaps are counted only while at most one publisher is matched (none
  heard yet counts as one: a message proves its writer is there, and its
  matched event may come after it);
- any other change of the matched count, and a number that does not go
  forward (a publisher restarted), start a new baseline: the next number
  is taken as it is, nothing counted before it;
- what is lost after the last message taken shows at the next one.
"""
from __future__ import annotations

# rmw's RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED: the middleware gives no numbers
UNSUPPORTED = 2 ** 64 - 1


class SequenceGaps:
    """Counts the numbers a reader skipped in one topic's publication sequence."""

    def __init__(self):
        self.missed = 0           # messages skipped, in total
        self.baselines = 0        # times the count started afresh (the rules above)
        self.supported = True     # False once the middleware gave no numbers
        self._last = None         # the last number taken since the baseline
        self._publishers = 0

    def publishers(self, count: int) -> None:
        """Hear the matched count of publishers change."""
        if count != self._publishers and not (self._publishers == 0 and count == 1):
            self._last = None
        self._publishers = count

    def taken(self, number: int) -> int:
        """Take a message's publication sequence number; return how many it shows missed."""
        if number >= UNSUPPORTED:
            self.supported = False
            return 0
        if self._publishers > 1:
            self._last = None
            return 0
        last, self._last = self._last, number
        if last is None or number <= last:
            self.baselines += 1
            return 0
        missed = number - last - 1
        self.missed += missed
        return missed
