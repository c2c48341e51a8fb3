"""
joint_trajectory_controller's rules for a trajectory on the hub, without ROS.

Read from ros2_controllers' jazzy branch (joint_trajectory_controller.cpp:
validate_trajectory_msg; trajectory.cpp: Trajectory::sample,
interpolate_between_points, deduce_from_derivatives) and followed by the
FollowJointTrajectory action.  The controller here has one joint, ``hub``,
position and velocity state interfaces, and commands positions.

Checks, in JTC's order (the first that fails is the reason):

- the joint names are exactly the controller's (partial goals are not
  allowed: ``allow_partial_joints_goal`` false), none unknown;
- there are points;
- with ``allow_nonzero_velocity_at_trajectory_end`` false (JTC's default),
  the last point's velocities are zero (within float epsilon);
- a non-zero header stamp plus the last point's time is not in the past;
- times increase strictly;
- every point has one position per joint, and velocities and accelerations
  empty or one per joint; with ``allow_integration_in_goal_trajectories``
  (default false) positions may be left out of a point that gives
  velocities or accelerations;
- no efforts (the controller has no effort command interface).

Then what this arm adds, because the plant must be able to follow it: at
most MAX_POINTS points, finite values, no accelerations without velocities
(JTC interpolates nothing there and commands position 0).

Sampling: the trajectory starts at its stamp, or at receipt for stamp 0.
At receipt JTC inserts the hub's present state (angle, rate, acceleration 0
where the first point gives one) as a point before the trajectory, so a
first point later than receipt, or a stamp in the future, is reached by a
spline from the hub's state at receipt (it does not wait, and does not stop
the hub).  A point whose positions are missing gets them by JTC's
integration (``deduce_from_derivatives``: velocity from the mean
acceleration, position from the mean velocity over the segment), so a
velocity-only point is reached with the rate ramping linearly.  A segment
is quintic where both ends give velocities and accelerations, cubic where
both give velocities, linear otherwise.  Where receipt falls after the
first point (a stamp in the past), the segment under receipt is followed
from its own points, as JTC does; the hub must already be on it (see the
physical checks in sim/engine.py).  After the last point the hub holds the
last position (JTC's position command), at rate 0.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.sim.trajectory import _cubic
from flexbeam_sim.sim.trajectory import _linear
from flexbeam_sim.sim.trajectory import _quintic
from flexbeam_sim.sim.trajectory import AngleProfile

JOINTS = ('hub',)
# A command's cost is bounded by its size before anything loops over it:
# 10 000 points is 100 s at 100 Hz, more than a planner sends for one arm.
MAX_POINTS = 10_000
FLOAT_EPSILON = 1.1920928955078125e-07    # std::numeric_limits<float>::epsilon()


class Refused(ValueError):
    """A trajectory JTC (or this plant) refuses; the message says why."""


@dataclass(frozen=True)
class Options:
    """JTC's parameters that decide what a trajectory may be (names as JTC's)."""

    allow_integration_in_goal_trajectories: bool = False
    allow_nonzero_velocity_at_trajectory_end: bool = False


def options_of(settings: dict) -> Options:
    """Return the options the node's settings give (a recording before them: JTC's defaults)."""
    return Options(settings.get('allow_integration_in_goal_trajectories', False),
                   settings.get('allow_nonzero_velocity_at_trajectory_end', False))


@dataclass
class Point:
    """One point for the hub: time from start (s) and the values given (None = absent)."""

    t: float
    p: float | None = None
    v: float | None = None
    a: float | None = None


def _seconds(d) -> float:
    return d.sec + d.nanosec * 1e-9


def _ns(d) -> int:
    return d.sec * 1_000_000_000 + d.nanosec


def validate(msg, now_ns: int, options: Options = Options(), joints=JOINTS) -> None:
    """Refuse (Refused) what JTC's validate_trajectory_msg refuses, in its order."""
    points = msg.points
    if len(points) > MAX_POINTS:
        raise Refused(f'trajectory has {len(points)} points, more than the {MAX_POINTS} a '
                      'command may carry here (split it, or sample it more coarsely)')
    names = list(msg.joint_names[:len(joints) + 1])
    if len(msg.joint_names) != len(joints):
        raise Refused(f"Joints on incoming trajectory don't match the controller joints "
                      f"({', '.join(joints)}; got {len(msg.joint_names)} joint names)")
    if not names:
        raise Refused('Empty joint names on incoming trajectory.')
    if not points:
        raise Refused('Empty trajectory received.')
    for name in names:
        if name not in joints:
            raise Refused(f"Incoming joint {name[:40]!r} doesn't match the controller's joints "
                          f"({', '.join(joints)}).")
    if not options.allow_nonzero_velocity_at_trajectory_end:
        for name, v in zip(names, points[-1].velocities):
            if not abs(v) <= FLOAT_EPSILON:
                raise Refused(f'Velocity of last trajectory point of joint {name} is not zero: '
                              f'{v:.15f} (allow_nonzero_velocity_at_trajectory_end is false)')
    header = getattr(msg, 'header', None)     # a recorded message read field by field may lack it
    stamp_ns = _ns(header.stamp) if header is not None else 0
    if stamp_ns != 0 and stamp_ns + _ns(points[-1].time_from_start) < now_ns:
        raise Refused(
            f'Received trajectory with non-zero start time ({stamp_ns * 1e-9:f}) that ends in '
            f'the past ({(stamp_ns + _ns(points[-1].time_from_start)) * 1e-9:f}; now is '
            f'{now_ns * 1e-9:f})')
    n = len(joints)
    previous = None
    for i, point in enumerate(points):
        t = _ns(point.time_from_start)
        if i > 0 and t <= previous:
            raise Refused(f'Time between points {i - 1} and {i} is not strictly increasing, it '
                          f'is {previous * 1e-9:f} and {t * 1e-9:f} respectively')
        previous = t
        sizes = (len(point.positions), len(point.velocities), len(point.accelerations))
        if options.allow_integration_in_goal_trajectories:
            if sizes == (0, 0, 0):
                raise Refused('The given trajectory has no position, velocity, or acceleration '
                              'points.')
            allowed_empty = ('positions', 'velocities', 'accelerations')
        else:
            allowed_empty = ('velocities', 'accelerations')
        for field, size in zip(('positions', 'velocities', 'accelerations'), sizes):
            if size != n and not (size == 0 and field in allowed_empty):
                hint = (' (velocity-only points need allow_integration_in_goal_trajectories)'
                        if field == 'positions' and size == 0 else '')
                raise Refused(f'Mismatch between joint_names size ({n}) and {field} ({size}) at '
                              f'point #{i}.{hint}')
        if len(point.effort):
            raise Refused('Trajectories with effort fields are only supported for controllers '
                          "using the 'effort' command interface.")
        for field, size in zip(('positions', 'velocities', 'accelerations'), sizes):
            if size and not all(math.isfinite(x) for x in getattr(point, field)):
                raise Refused(f'trajectory {field} at point #{i} are not finite')
        if sizes[2] and not sizes[1] and sizes[0]:
            raise Refused(f'point #{i} gives positions and accelerations without velocities: '
                          'joint_trajectory_controller interpolates nothing there')


def points_of(msg, joint=JOINTS[0]) -> list[Point]:
    """Return the hub's column of a validated trajectory message."""
    j = list(msg.joint_names).index(joint)

    def value(seq):
        return float(seq[j]) if len(seq) else None

    return [Point(_seconds(p.time_from_start), value(p.positions), value(p.velocities),
                  value(p.accelerations)) for p in msg.points]


def _deduce(a: Point, b: Point, h: float) -> None:
    """Give b its missing position (and velocity) by integration: JTC's deduce_from_derivatives."""
    if b.p is not None:
        return
    if a.v is None:
        a.v = 0.0
    if b.v is None:
        if a.a is None:
            a.a = 0.0
        b.v = a.v + (a.a + b.a) * 0.5 * h
    b.p = a.p + (a.v + b.v) * 0.5 * h


def _segment(a: Point, b: Point, h: float):
    _deduce(a, b, h)
    if a.v is not None and b.v is not None:
        if _straight(a, b, h):
            return (a.p, a.v), 'cubic'
        if a.a is not None and b.a is not None:
            return _quintic(a.p, a.v, a.a, b.p, b.v, b.a, h), 'quintic'
        return _cubic(a.p, a.v, b.p, b.v, h), 'cubic'
    return _linear(a.p, b.p, h), 'linear'


def _straight(a: Point, b: Point, h: float) -> bool:
    """
    Tell whether JTC's spline from a to b is the line of one held rate.

    So it is where both give the same velocity (and no acceleration) and the
    positions lie on its line to within their own rounding: the spline then
    leaves the line by no more than that rounding, and the plant may take the
    segment as a held rate (model/transition.py, the exact held stretches).
    """
    if a.v != b.v or (a.a or 0.0) != 0.0 or (b.a or 0.0) != 0.0:
        return False
    off = b.p - (a.p + a.v * h)
    rounding = math.ulp(max(abs(a.p), abs(b.p))) + abs(a.v) * math.ulp(max(abs(b.t), h))
    return abs(off) <= 4.0 * rounding


def plan(points: list[Point], start: float, receipt: float, hub_angle: float,
         hub_rate: float, final_rate: float = 0.0) -> AngleProfile:
    """
    Return the hub angle JTC commands for `points` (module docstring), as a profile.

    start: simulation time of time_from_start 0 (the stamp, or receipt for
    stamp 0); receipt: simulation time the trajectory is taken at, with
    the hub at hub_angle, hub_rate.  Times in the profile are from start.
    final_rate: the rate after the last point (JTC's position command: 0).
    """
    points = [Point(p.t, p.p, p.v, p.a) for p in points]      # deduction writes into them
    now = receipt - start
    if now < points[0].t:
        first = points[0]
        # the hub's state: position and velocity interfaces, acceleration 0 where asked for
        before = Point(now, hub_angle, hub_rate, 0.0 if first.a is not None else None)
        knots = [before] + points
    else:
        # receipt at or after the first point: JTC samples the segment under it
        i = 0
        while i + 1 < len(points) and points[i + 1].t <= now:
            h = points[i + 1].t - points[i].t
            _deduce(points[i], points[i + 1], h)
            i += 1
        knots = points[i:]
    if knots[0].p is None:      # a trajectory entered past its first point, positions unknown
        raise Refused('the trajectory starts before now at a point without positions: '
                      'there is nothing to integrate its positions from')
    coefficients, kinds = [], set()
    for a, b in zip(knots, knots[1:]):
        c, kind = _segment(a, b, b.t - a.t)
        coefficients.append(c)
        kinds.add(kind)
    last = knots[-1]
    times = [k.t for k in knots]
    # after the last point the hub holds its position: one constant piece of no length
    coefficients.append((last.p,))
    times.append(times[-1])
    kind = ('quintic' if 'quintic' in kinds else 'cubic' if 'cubic' in kinds else 'linear')
    return AngleProfile(start, tuple(times), tuple(coefficients), final_rate, kind)


def end_velocity(points: list[Point]) -> float:
    """Return the last point's velocity (0 where it gives none)."""
    return points[-1].v or 0.0


# -- the action's tolerances and outcome (joint_trajectory_controller tolerances.hpp) ----------
ERASE = -1.0


@dataclass(frozen=True)
class Tolerances:
    """Position tolerances on the hub (0 = not checked) and the goal time (0 = wait forever)."""

    path: float = 0.0
    goal: float = 0.0
    goal_time: float = 0.0


def _resolve(default: float, given: float) -> float:
    """Resolve as JTC's resolve_tolerance_source: > 0 given, -1 erased (0), 0 the default."""
    if given > 0.0:
        return given
    if abs(given - ERASE) < FLOAT_EPSILON:
        return 0.0
    if given < 0.0:
        raise ValueError('illegal tolerance')
    return default


def goal_tolerances(defaults: Tolerances, goal_time: float, path, goal,
                    joints=JOINTS) -> tuple[Tolerances, str]:
    """
    Merge a goal's tolerances into the defaults as JTC does; (tolerances, why defaults).

    path, goal: (name, position) pairs of control_msgs/JointTolerance.  A
    joint not in the controller, or an illegal value, makes JTC use the
    defaults for all of them; the second value says why ('' if not).
    Velocity and acceleration tolerances are not checked by JTC with a
    position command interface (it computes no velocity error), nor here.
    """
    try:
        time_tolerance = _resolve(defaults.goal_time, goal_time)
    except ValueError:
        return defaults, f'illegal goal_time_tolerance {goal_time:g}: using the defaults'
    values = {'path': defaults.path, 'goal': defaults.goal}
    for which, given in (('path', path), ('goal', goal)):
        for name, position in given:
            if name not in joints:
                return defaults, (f'joint {name[:40]!r} in goal.{which}_tolerance does not '
                                  'exist: using the defaults')
            try:
                values[which] = _resolve(values[which], position)
            except ValueError:
                return defaults, (f'joint {name[:40]!r} in goal.{which}_tolerance has an '
                                  'invalid position tolerance: using the defaults')
    return Tolerances(values['path'], values['goal'], time_tolerance), ''


SUCCEEDED, PATH_VIOLATED, GOAL_VIOLATED = 'succeeded', 'path', 'goal'


def outcome(profile: AngleProfile, tolerances: Tolerances, t: float, actual: float,
            first: bool) -> tuple[str, str] | None:
    """
    Judge a goal at time t with the hub at `actual` (JTC's update()); None = going on.

    Path tolerance before the last point (and at the first sample); after
    it, success inside the goal tolerance, else an abort once the goal time
    tolerance (if not 0) has passed.
    """
    error = profile.angle(t) - actual
    before_end = t < profile.end
    if (before_end or first) and tolerances.path > 0.0 and abs(error) > tolerances.path:
        return PATH_VIOLATED, (f'Aborted due to path tolerance violation (position error '
                               f'{error:.3g} rad, tolerance {tolerances.path:g} rad)')
    if before_end:
        return None
    if not (tolerances.goal > 0.0 and abs(error) > tolerances.goal):
        return SUCCEEDED, 'Goal successfully reached!'
    late = t - profile.end
    if tolerances.goal_time != 0.0 and late > tolerances.goal_time:
        return GOAL_VIOLATED, (f'Aborted due to goal_time_tolerance exceeding by {late:f} '
                               'seconds')
    return None
