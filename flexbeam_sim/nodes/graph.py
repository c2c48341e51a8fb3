"""
Another node of the same full name on the graph: found and reported.

Two simulators named /sim on one domain split every parameter set and
`~/reset` between them, and a planner asks whichever answers first; ROS
itself says nothing.  The node looks at the graph's names (at start-up, once
discovery has had a moment, and at every diagnostics report) and reports a
duplicate as ERROR in its `graph` status and in its log, once when it comes
and once when it is gone.  No ROS here: the node passes the graph's
(name, namespace) pairs in.
"""
from __future__ import annotations

from flexbeam_sim.sim.status import ERROR
from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Status


def full_name(name: str, namespace: str) -> str:
    return namespace.rstrip('/') + '/' + name


class DuplicateWatch:
    """Count the other nodes named as ours; `look` says what changed, `status` what holds."""

    def __init__(self, our_name: str):
        self.name = our_name
        self.others = 0       # nodes of our full name besides us, at the last look
        self.looks = 0

    def look(self, names_and_namespaces) -> str | None:
        """Take the graph's (name, namespace) pairs (ours among them); a log line if it changed."""
        ours = sum(full_name(n, ns) == self.name for n, ns in names_and_namespaces)
        others = max(ours - 1, 0)
        before, self.others = self.others, others
        self.looks += 1
        if others == before:
            return None
        if others:
            return (f'{others} other node(s) named {self.name} on this domain: parameter sets, '
                    f'services and planners reach only one of us. Give each a name or a '
                    f'namespace of its own (--ros-args -r __ns:=/arm1)')
        return f'the other node named {self.name} is gone'

    def status(self) -> Status:
        if self.others:
            return Status('graph', ERROR,
                          f'{self.others} other node(s) named {self.name} on this domain',
                          {'nodes of this name': self.others + 1})
        return Status('graph', OK, f'the only node named {self.name}',
                      {'nodes of this name': 1})
