"""
When the `sim` node publishes what, and where a stepping batch stops.

No ROS here: the node asks an `OutputSchedule` how many steps to take
before it must look at the state again, and what is due where it stopped.

Three outputs come at instants of simulation time: the state
(joint_states, tip/deflection, hub/torque) every publish period, the
marker every marker period, /clock every clock period.  Each goes out at
the first model step at or after its instant, the only times the model
has, and at most once per step.

A batch stops at the instants of the outputs that read the model's state
and are taken (by a subscriber, a recording, or lockstep), so the steps
between them go as one product (Engine.advance).  /clock reads only the
time, so its instants never cut a batch: after each call the node
publishes those the call passed (`clock_steps`), in order and each with
the stamp of its own step, before the outputs of the step it stopped at.
With no state output taken, a batch that takes products stops every
UNWATCHED_STEPS steps, so that the wall deadline is still looked at
often (a batch stepped one by one stops at the state instants: the node
decides, by `Engine.takes_products`); those stops sit on a fixed grid of
steps, so a run at real_time_factor 0 cuts the same calls every time.
"""
from __future__ import annotations

import math

from flexbeam_sim.sim.pacing import next_publication

# Long enough that a held stretch goes in few products and /clock leaves in
# bursts; a product of this many steps costs about what a few single steps
# do, so the deadline is still looked at well within a batch budget.
UNWATCHED_STEPS = 100
# Of a time step: an instant this close to a step falls on it.
TOLERANCE = 1e-6


class OutputSchedule:
    """The next instant of each output, and the stops of a stepping batch."""

    def __init__(self, publish_period: float, marker_period: float, clock_period: float):
        """Periods in simulation seconds; marker_period math.inf for no marker."""
        self.publish_period = publish_period
        self.marker_period = marker_period
        self.clock_period = clock_period
        self.restart(0.0)

    def restart(self, t: float) -> None:
        """Set the next instant of each output after simulation time t."""
        self.next_state = next_publication(t, self.publish_period)
        self.next_marker = next_publication(t, self.marker_period) \
            if math.isfinite(self.marker_period) else math.inf
        self.next_clock = next_publication(t, self.clock_period)

    def steps_to_stop(self, t: float, dt: float, state: bool, marker: bool) -> int:
        """
        Count the steps of length dt from time t to the next stop (at least one).

        `state` and `marker` tell which outputs are taken; with neither,
        the next multiple of UNWATCHED_STEPS steps.
        """
        if state or marker:
            upcoming = min(self.next_state if state else math.inf,
                           self.next_marker if marker else math.inf)
        else:
            upcoming = next_publication(t, UNWATCHED_STEPS * dt)
        return max(1, math.ceil((upcoming - t - TOLERANCE * dt) / dt))

    def due(self, t: float, dt: float) -> tuple[bool, bool]:
        """Tell whether the state and the marker are due at time t (a step of length dt)."""
        slack = TOLERANCE * dt
        return t >= self.next_state - slack, t >= self.next_marker - slack

    def state_sent(self, t: float) -> None:
        self.next_state = next_publication(t, self.publish_period)

    def marker_sent(self, t: float) -> None:
        self.next_marker = next_publication(t, self.marker_period)

    def clock_sent(self, t: float) -> None:
        self.next_clock = next_publication(t, self.clock_period)

    def clock_steps(self, start: int, end: int, dt: float, time_at) -> list[int]:
        """
        Give the steps in (start, end] that carry a /clock instant, moving past them.

        `time_at(step)` is the simulation time of a step, dt their length.
        Each instant is given the first step at or after it, counted from
        the step before, as a batch stopping there would have counted it.
        """
        slack = TOLERANCE * dt
        steps, base = [], start
        while True:
            step = base + max(1, math.ceil((self.next_clock - time_at(base) - slack) / dt))
            if step > end:
                return steps
            steps.append(step)
            self.clock_sent(time_at(step))
            base = step
