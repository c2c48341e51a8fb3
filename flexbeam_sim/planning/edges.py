"""
A held-rate maneuver as trajectory points with positions and velocities.

joint_trajectory_controller (JTC) refuses points without positions unless
allow_integration_in_goal_trajectories is set, and then integrates them into
linear rate ramps between the points, not held rates.  Between two points
whose velocities are both the held rate and whose positions lie on that
rate's line, JTC's cubic is that line; so every rate edge becomes a pair of
points EDGE apart, the first at the rate before, the second at the rate
after, their positions the held-rate angle half an EDGE either side of the
edge.  JTC's cubic between the pair then ramps the rate linearly across it
(the positions differ by the mean rate times EDGE), and outside the pairs
the angle is the held-rate maneuver's, delayed by half an EDGE.  The
simulator takes a ramp that short as a rate step (docs/drive_rules.md).

No ROS here: times come out in integer nanoseconds, time_from_start's unit.
"""
from __future__ import annotations

EDGE_NS = 1     # the shortest time_from_start can put two points apart


def held_rate_points(times, rates, angle: float = 0.0) -> list[tuple[int, float, float]]:
    """
    Return (time_from_start ns, position rad, velocity rad/s) for a held-rate maneuver.

    times (s, increasing, the first >= 0) and rates (rad/s): the rate is
    rates[i] from times[i] to times[i + 1], 0 before times[0] and rates[-1]
    after the last; angle is the hub's angle at the start.  Each edge is
    put on the nanosecond grid (as a velocity-only point's time was).
    """
    edges = [int(round(t * 1e9)) for t in times]
    if any(b - a <= EDGE_NS for a, b in zip(edges, edges[1:])):
        raise ValueError('rate edges closer than 2 ns cannot each get a pair of points')
    if edges and edges[0] < 0:
        raise ValueError(f'the first edge is at a negative time, {times[0]:g} s')
    points, before = [], 0.0
    position, at = angle, None       # the angle at the end of the last pair, and when
    for ns, rate in zip(edges, rates):
        # the line of the held rate from the last pair to this one, in the points'
        # own arithmetic: JTC's cubic between them is then straight to the last bit
        if at is not None:
            position = position + before * ((ns - at) * 1e-9)
        points.append((ns, position, float(before)))
        position = position + 0.5 * (before + rate) * (EDGE_NS * 1e-9)
        at = ns + EDGE_NS
        points.append((at, position, float(rate)))
        before = rate
    return points
