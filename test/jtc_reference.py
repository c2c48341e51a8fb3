"""
A reference sampler written from joint_trajectory_controller's documented rules (Jazzy).

Imports nothing from flexbeam_sim.  From the JTC user documentation
(doc/trajectory.rst, doc/userdoc.rst) and Trajectory::sample:

- the trajectory starts at header.stamp, or when it is first sampled if the
  stamp is zero;
- the state at that first sample is a point before the trajectory; the
  desired state runs from it to the first point by the spline the first
  point's fields allow, whenever the first point is due (a future stamp
  included);
- between points: position only, linear; with velocities, the cubic that
  meets both ends' positions and velocities; with accelerations too, the
  quintic that meets all three;
- with allow_integration_in_goal_trajectories, a point without positions
  gets them by integrating: its velocity from the mean of the two
  accelerations, its position from the mean of the two velocities;
- after the last point the desired position is the last point's.

Splines here are solved as linear systems (numpy) from their end
conditions, not from closed forms.
"""
import numpy as np


def _solve(h, start, end):
    """Return polynomial coefficients meeting derivative conditions at s = 0 and s = h."""
    order = len(start) + len(end)
    rows, rhs = [], []
    for s, conditions in ((0.0, start), (h, end)):
        for d, value in enumerate(conditions):
            row = []
            for k in range(order):
                if k < d:
                    row.append(0.0)
                else:
                    factor = 1.0
                    for j in range(d):
                        factor *= (k - j)
                    row.append(factor * s ** (k - d))
            rows.append(row)
            rhs.append(value)
    return np.linalg.solve(np.array(rows), np.array(rhs))


def _conditions(point, partner):
    """End conditions a point gives a segment: as many as both ends give."""
    out = [point['p']]
    if point.get('v') is not None and partner.get('v') is not None:
        out.append(point['v'])
        if point.get('a') is not None and partner.get('a') is not None:
            out.append(point['a'])
    return out


class Reference:
    """Desired hub position of a trajectory, as JTC samples it."""

    def __init__(self, points, stamp, receipt, position, velocity):
        """Points: dicts t (s from start), p, v, a (absent or None = not given)."""
        self.start = stamp if stamp != 0.0 else receipt
        pts = [dict(p) for p in points]
        for p in pts:
            p['t'] = self.start + p['t']
        self.receipt = receipt
        before = {'t': receipt, 'p': position, 'v': velocity,
                  'a': 0.0 if pts[0].get('a') is not None else None}
        if receipt < pts[0]['t']:
            pts = [before] + pts
        for a, b in zip(pts, pts[1:]):
            if b.get('p') is None:
                av = a.get('v') or 0.0
                if b.get('v') is None:
                    b['v'] = av + ((a.get('a') or 0.0) + b['a']) * 0.5 * (b['t'] - a['t'])
                b['p'] = a['p'] + (av + b['v']) * 0.5 * (b['t'] - a['t'])
                a['v'] = av
        self.points = pts

    def position(self, t):
        pts = self.points
        if t >= pts[-1]['t']:
            return pts[-1]['p']
        for a, b in zip(pts, pts[1:]):
            if a['t'] <= t < b['t']:
                c = _solve(b['t'] - a['t'], _conditions(a, b), _conditions(b, a))
                s = t - a['t']
                return float(sum(ck * s ** k for k, ck in enumerate(c)))
        return pts[0]['p']
