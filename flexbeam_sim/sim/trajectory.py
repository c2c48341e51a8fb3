"""
Hub angle profiles, and the package's own trajectories interpolated as JTC does.

hub/trajectory and FollowJointTrajectory goals are checked and planned by
sim/jtc.py (JTC's rules, velocity-only points refused or integrated); the
AngleProfile it plans into is here.  build_profile below serves the
package's own drives (sim/spin_hold.py, the benchmarks), with its own rule
for velocity-only points.

No ROS here: the points come in as plain lists, so the rule can be read and
tested without a graph.  The rule, by what every point gives for the hub:

- positions only: linear between points (a rate step at every point);
- positions and velocities: a cubic spline per segment, matching position
  and velocity at both ends (no rate steps: the hub torque stays finite);
- positions, velocities and accelerations: a quintic spline per segment,
  also matching the accelerations (no acceleration steps either);
- velocities only, which joint_trajectory_controller does not define: each
  point's velocity is held until the next point (a rate step at every
  point) and the angle integrates it from the hub's angle.  A planned pulse
  is sent this way, so its rate edges fall exactly on the points.
- accelerations without velocities and positions are refused: they do not
  fix a motion.

A first point later than time 0 is reached from the hub's present state
(angle, rate, zero acceleration) by the same rule; before `start` the hub
holds its angle.  After the last point the hub keeps the last point's
velocity (0 when the points give none).
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
import math

from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.sim.shown import shown_limit

# A first trajectory point at time 0 must start where the hub is; closer than
# this counts as "there" (rounding in whoever computed the positions).
START_TOLERANCE = 1e-6
# Rate samples per segment when checking a spline against max_velocity.
_RATE_SAMPLES = 32
# A curved piece this fraction of a step long, or shorter, is a rate step to
# the model (AngleProfile.pieces): the angle in it differs from the step's by
# at most the rate change times an eighth of its length.
RAMP_AS_STEP = 1e-3


class TrajectoryError(ValueError):
    """Points that do not make a motion the hub can follow; the message says why."""


@dataclass(frozen=True)
class AngleProfile:
    """
    Hub angle as a piecewise polynomial of time.

    Segment i runs from times[i] to times[i + 1] (s after `start`) and gives
    the angle as sum(c[k] * s**k) in s = time - times[i].  Pure Python on
    purpose: it is evaluated once per model step, and numpy's per-call
    overhead is larger than the whole evaluation (docs/architecture.md).
    """

    start: float          # simulation time at which time_from_start is zero
    times: tuple          # knot times, s from start, increasing
    coefficients: tuple   # per segment, the polynomial's coefficients, lowest order first
    final_rate: float     # rad/s held after the last knot
    interpolation: str    # 'linear', 'cubic', 'quintic' or 'velocity steps'

    @property
    def end(self) -> float:
        return self.start + self.times[-1]

    @property
    def final_angle(self) -> float:
        return _poly(self.coefficients[-1], self.times[-1] - self.times[-2])

    def angle(self, t: float) -> float:
        """Hub angle at simulation time t, rad."""
        tau = t - self.start
        times = self.times
        if tau <= times[0]:
            return self.coefficients[0][0]
        if tau >= times[-1]:
            return self.final_angle + self.final_rate * (tau - times[-1])
        i = bisect_right(times, tau) - 1
        return _poly(self.coefficients[i], tau - times[i])

    def segment(self, t: float) -> tuple[float | None, float]:
        """
        Return (rate, end) of the piece a step from t lies on: rad/s, s.

        rate is None where the piece is curved (cubic, quintic): only a
        straight piece holds the hub at one rate (model/transition.py).
        """
        tau = t - self.start
        times = self.times
        if tau < times[0]:
            return 0.0, self.start + times[0]
        if tau >= times[-1]:
            return self.final_rate, math.inf
        i = bisect_right(times, tau) - 1
        c = self.coefficients[i]
        straight = all(a == 0.0 for a in c[2:])
        return (c[1] if len(c) > 1 else 0.0) if straight else None, self.start + times[i + 1]

    def pieces(self, t: float, t_next: float, smooth: bool = False) -> list | None:
        """
        Split the step from t to t_next where its rate changes: a list of (duration s, rate rad/s).

        Split at the knots inside the step, so that a velocity step off the
        step grid is taken where it is; None where a piece is curved, or
        with `smooth` a gauss_legendre.SmoothPiece for it (its motion at the
        stage times, from its own polynomial: a knot's kink stays outside).
        """
        pieces, a = [], t
        # a knot within rounding of the step's ends splits nothing (each new length
        # would build the model's step factors anew)
        tiny, carried, begun = 1e-9 * (t_next - t), [0.0], [(t, t)]

        def add(a, b, rate):
            # rate None: the curved piece the profile is on at a
            if b - a < tiny and pieces:
                last = pieces[-1]
                pieces[-1] = self._curved(begun[0][0], b, begun[0][1]) \
                    if isinstance(last, SmoothPiece) else (last[0] + b - a, last[1])
            elif b - a < tiny:
                carried[0] += b - a
            else:
                begun[0] = (a - carried[0], a)
                pieces.append(self._curved(a - carried[0], b, a) if rate is None
                              else (b - a + carried[0], rate))
                carried[0] = 0.0

        while a < t_next:
            rate, end = self.segment(a)
            ramp = None if rate is not None else self._ramp(a, RAMP_AS_STEP * (t_next - t))
            if rate is None and ramp is None and not smooth:
                return None
            if ramp is not None:
                middle, before, after, end = ramp
            b = min(end, t_next)
            if b <= a:                  # the knot rounds onto a
                b = min(math.nextafter(a, math.inf), t_next)
            if ramp is None:
                add(a, b, rate)
            else:
                if a < middle:
                    add(a, min(middle, b), before)
                if b > middle:
                    add(max(a, middle), b, after)
            a = b
        return pieces

    def _curved(self, t0: float, t1: float, at: float) -> SmoothPiece:
        """Sample the curved piece the profile is on at time `at`, from t0 to t1."""
        i = bisect_right(self.times, at - self.start) - 1
        c, base = self.coefficients[i], self.start + self.times[i]
        return SmoothPiece.of(t0, t1, lambda t: _poly(c, t - base),
                              lambda t: (_poly_rate(c, t - base),
                                         _poly_acceleration(c, t - base)))

    def _ramp(self, t: float, shortest: float):
        """
        Return (middle, rate before, rate after, end) of a curved piece at t, if that short.

        A rate ramp that short (a pair of trajectory points at a rate edge,
        planning/edges.py) is to the model a rate step: held rates at its end
        rates, split where the angle across it comes out as the piece's own.
        None for a longer piece, or one whose angle no split gives.
        """
        tau = t - self.start
        i = bisect_right(self.times, tau) - 1
        h = self.times[i + 1] - self.times[i]
        if not 0.0 < h <= shortest:
            return None
        c = self.coefficients[i]
        before, after = _poly_rate(c, 0.0), _poly_rate(c, h)
        if before == after:
            return None
        # before * s + after * (h - s) = the piece's turn
        s = (_poly(c, h) - c[0] - after * h) / (before - after)
        if not 0.0 <= s <= h:
            return None
        start = self.start + self.times[i]
        return start + s, before, after, self.start + self.times[i + 1]

    def rate(self, t: float) -> float:
        """Hub rate at simulation time t, rad/s (the profile's own, before the plant)."""
        tau = t - self.start
        times = self.times
        if tau < times[0]:
            return 0.0
        if tau >= times[-1]:
            return self.final_rate
        i = bisect_right(times, tau) - 1
        return _poly_rate(self.coefficients[i], tau - times[i])


def _poly(c, s):
    value = 0.0
    for a in reversed(c):
        value = value * s + a
    return value


def _poly_rate(c, s):
    value = 0.0
    for k in range(len(c) - 1, 0, -1):
        value = value * s + k * c[k]
    return value


def _poly_acceleration(c, s):
    value = 0.0
    for k in range(len(c) - 1, 1, -1):
        value = value * s + k * (k - 1) * c[k]
    return value


def _linear(p0, p1, h):
    return (p0, (p1 - p0) / h)


def _cubic(p0, v0, p1, v1, h):
    d = (p1 - p0) / h
    return (p0, v0, (3.0 * d - 2.0 * v0 - v1) / h, (v0 + v1 - 2.0 * d) / (h * h))


def _quintic(p0, v0, a0, p1, v1, a1, h):
    dp = p1 - p0
    return (p0, v0, 0.5 * a0,
            (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h * h) / (2.0 * h ** 3),
            (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h * h)
            / (2.0 * h ** 4),
            (12.0 * dp - 6.0 * (v1 + v0) * h - (a0 - a1) * h * h) / (2.0 * h ** 5))


def build_profile(times, positions=None, velocities=None, accelerations=None, *,
                  start: float, hub_angle: float, hub_rate: float = 0.0,
                  max_velocity: float = math.inf) -> AngleProfile:
    """
    Build the hub angle profile for points given by their columns (lists or None).

    times are s from `start`, increasing strictly and >= 0; hub_angle and
    hub_rate are the hub's state at `start`.  Raises TrajectoryError when the
    points do not make a motion or it is faster than max_velocity anywhere.
    """
    times = [float(t) for t in times]
    if not times:
        raise TrajectoryError('trajectory has no points')
    if times[0] < 0.0:
        raise TrajectoryError(f'trajectory starts at negative time_from_start {times[0]:g} s')
    for a, b in zip(times, times[1:]):
        if not b > a:
            raise TrajectoryError(
                f'trajectory times must increase strictly, got {a:g} s then {b:g} s')
    if positions is None and velocities is None:
        raise TrajectoryError(
            'trajectory points give neither positions nor velocities for the hub'
            + (' (accelerations alone do not fix a motion)' if accelerations else ''))
    if velocities is not None and max(abs(v) for v in velocities) > max_velocity:
        fastest = max(abs(v) for v in velocities)
        raise TrajectoryError(f'trajectory velocity {fastest:g} rad/s exceeds max_velocity '
                              f'{max_velocity:g} rad/s')
    final_rate = velocities[-1] if velocities is not None else 0.0
    if positions is None:
        return _velocity_steps(times, velocities, start, hub_angle, final_rate)

    if accelerations is not None and velocities is None:
        raise TrajectoryError('trajectory gives accelerations without velocities: '
                              'joint_trajectory_controller needs both for a quintic spline')
    n = len(times)
    vel = velocities if velocities is not None else [0.0] * n
    acc = accelerations if accelerations is not None else [0.0] * n
    if times[0] == 0.0:
        if abs(positions[0] - hub_angle) > START_TOLERANCE:
            raise TrajectoryError(
                f'trajectory starts at time 0 at {positions[0]:g} rad, but the hub is at '
                f'{hub_angle:g} rad (give the first point a later time to move there)')
        knot_t, knot_p, knot_v, knot_a = times, list(positions), list(vel), list(acc)
    else:
        knot_t = [0.0] + times
        knot_p = [hub_angle] + list(positions)
        knot_v = [hub_rate] + list(vel)
        knot_a = [0.0] + list(acc)
    if velocities is None:
        kind = 'linear'
    elif accelerations is None:
        kind = 'cubic'
    else:
        kind = 'quintic'
    segments = []
    for i in range(len(knot_t) - 1):
        h = knot_t[i + 1] - knot_t[i]
        if kind == 'linear':
            c = _linear(knot_p[i], knot_p[i + 1], h)
        elif kind == 'cubic':
            c = _cubic(knot_p[i], knot_v[i], knot_p[i + 1], knot_v[i + 1], h)
        else:
            c = _quintic(knot_p[i], knot_v[i], knot_a[i], knot_p[i + 1], knot_v[i + 1],
                         knot_a[i + 1], h)
        _check_rate(c, h, knot_t[i], max_velocity)
        segments.append(c)
    if len(knot_t) == 1:   # one point at time 0, where the hub is: hold it
        segments.append((knot_p[0],))
        knot_t = [0.0, 0.0]
    return AngleProfile(start, tuple(knot_t), tuple(segments), final_rate, kind)


def _velocity_steps(times, velocities, start, hub_angle, final_rate):
    knot_t = ([0.0] if times[0] > 0.0 else []) + times
    offset = len(knot_t) - len(times)
    rates = [0.0] * offset + list(velocities)
    segments = []
    angle = hub_angle
    for i in range(len(knot_t) - 1):
        segments.append((angle, rates[i]))
        angle += rates[i] * (knot_t[i + 1] - knot_t[i])
    if not segments:       # a single point at time 0: at once to its velocity
        segments.append((hub_angle, 0.0))
        knot_t = [0.0, 0.0]
    return AngleProfile(start, tuple(knot_t), tuple(segments), final_rate, 'velocity steps')


def _check_rate(c, h, t0, max_velocity):
    if not math.isfinite(max_velocity):
        return
    for j in range(_RATE_SAMPLES + 1):
        s = h * j / _RATE_SAMPLES
        rate = _poly_rate(c, s)
        if abs(rate) > max_velocity:
            raise TrajectoryError(
                f'trajectory moves at {rate:g} rad/s at {t0 + s:g} s, beyond max_velocity '
                f'{shown_limit(max_velocity, 6)} rad/s')
