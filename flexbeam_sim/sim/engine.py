"""
The simulation behind the `sim` node, without ROS: the drive rules and command acceptance.

Kept free of rclpy so that the node and replay's resimulation run the very
same rules.  Times here are simulation seconds; stamps are nanoseconds of the
node's clock (`Engine.origin_ns` + simulation time).  The rules (which
commands are refused, which command drives the hub and how, the command
timeout, validity faults, several steps at once) are written once, in
docs/drive_rules.md; this module is what they describe, and a change of one
is a change of the other.
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
import math

from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.transition import finishes
from flexbeam_sim.model.transition import HeldRate
from flexbeam_sim.model.transition import takes_products
from flexbeam_sim.sim import jtc
from flexbeam_sim.sim.sensors import Measurement
from flexbeam_sim.sim.sensors import Sensors
from flexbeam_sim.sim.shown import shown_limit
from flexbeam_sim.sim.trajectory import _check_rate
from flexbeam_sim.sim.trajectory import _poly_acceleration
from flexbeam_sim.sim.trajectory import _poly_rate
from flexbeam_sim.sim.trajectory import AngleProfile
from flexbeam_sim.sim.trajectory import START_TOLERANCE
from flexbeam_sim.sim.trajectory import TrajectoryError

VELOCITY, TORQUE, TRAJECTORY, RESET = 'velocity', 'torque', 'trajectory', 'reset'
JTC = 'jtc'     # a trajectory under joint_trajectory_controller's rules (sim/jtc.py)
COMMANDS = (VELOCITY, TORQUE, TRAJECTORY, JTC, RESET)
HUB_JOINT = 'hub'


class CommandRefused(ValueError):
    """A command that must not reach the plant; the message says why."""


@dataclass(frozen=True)
class Limits:
    max_velocity: float   # rad/s; 0 = derived from the scene
    max_torque: float     # N m; 0 = derived from the scene


def _check(value: float, limit: float, what: str, unit: str, limit_name: str) -> float:
    if not math.isfinite(value):
        raise CommandRefused(f'{what} command {value} is not finite')
    if abs(value) > limit:
        raise CommandRefused(f'{what} command {value:g} {unit} exceeds {limit_name} '
                             f'{shown_limit(limit, 6)} {unit}')
    return float(value)


def check_velocity(rate: float, limits: Limits) -> float:
    return _check(rate, limits.max_velocity, 'velocity', 'rad/s', 'max_velocity')


def check_torque(torque: float, limits: Limits) -> float:
    return _check(torque, limits.max_torque, 'torque', 'N m', 'max_torque')


# A trajectory may be stamped at most this far ahead of the simulation clock:
# further is a stamp on another clock (or a typo), and the hub would wait for years.
MAX_START_AHEAD = 86400.0     # s


@dataclass(frozen=True)
class PhysicalLimits:
    """
    What the scene's linear model can take, whatever max_velocity and max_torque allow.

    critical_rate: the first natural frequency (rad/s).  Without centrifugal
    stiffening the linear model softens as the spin grows and diverges at
    this rate; with stiffening (or a rigid arm) there is no such limit.
    step_torque: the largest torque step that keeps the tip within the
    model's validity: a step of torque tau accelerates the arm at
    tau / J, which loads the beam with rho A alpha (r0 + x) (and the
    payload's m alpha (r0 + L) at the tip); the response to a step bends
    the tip twice the static deflection of that load.
    rate_jump: the largest jump of the hub rate in one step (a velocity
    command is a one-step impulse) that keeps the tip within the validity:
    for one mode the free swing after an impulse is the first natural
    frequency times the static deflection per acceleration times the jump.
    """

    critical_rate: float = math.inf
    step_torque: float = math.inf
    first_frequency: float = math.inf   # rad/s, the beam at rest (stiffening or not)
    rate_jump: float = math.inf         # rad/s, largest rate jump in one step, as step_torque
    # rad/s^2, largest step of the hub's acceleration: step_torque without the hub's inertia
    step_acceleration: float = math.inf

    @classmethod
    def of(cls, plant: Plant, validity: float) -> 'PhysicalLimits':
        scene, beam = plant.scene, plant.beam
        if not scene.effects.flexure:
            return cls()
        first = float(plant.model.modes(1)[0][0]) / beam.time_scale
        critical = math.inf if scene.effects.centrifugal_stiffening else first
        stiffness = beam.youngs_modulus * beam.second_moment
        r0, length, rho_a = beam.hub_radius, beam.length, beam.density * beam.area
        tip_per_acceleration = (
            rho_a / (6.0 * stiffness) * (0.75 * r0 * length ** 4 + 0.55 * length ** 5)
            + scene.effects.payload_mass * (r0 + length) * length ** 3 / (3.0 * stiffness))
        acceleration = validity * length / (2.0 * tip_per_acceleration)
        jump = validity * length / (tip_per_acceleration * first)
        return cls(critical, acceleration * scene.rigid_inertia, first, jump, acceleration)

    def check_rate_jump(self, rate: float, previous: float) -> None:
        if abs(rate - previous) > SAFE_FRACTION * self.rate_jump:
            raise CommandRefused(
                f'velocity {rate:g} rad/s jumps the commanded rate by {abs(rate - previous):.3g} '
                f'rad/s in one step, more than {shown_limit(SAFE_FRACTION * self.rate_jump, 3)} '
                'rad/s: the '
                f'impulse would bend the tip past {VALIDITY_LIMIT:.0%} of the beam length, '
                'beyond the validity of the linear model (step up in smaller jumps or send a '
                'trajectory)')

    def check_velocity(self, rate: float) -> None:
        if math.isfinite(rate) and abs(rate) >= self.critical_rate:
            raise CommandRefused(
                f'velocity {rate:g} rad/s is at or above the first natural frequency '
                f'{self.critical_rate:.4g} rad/s: without centrifugal stiffening the linear '
                'model diverges there (turn effects.centrifugal_stiffening on to go faster)')

    def check_torque(self, torque: float) -> None:
        if math.isfinite(torque) and abs(torque) > self.step_torque:
            raise CommandRefused(
                f'torque {torque:g} N m would bend the tip beyond the validity of the linear '
                f'model at once (a step of more than {shown_limit(self.step_torque, 3)} N m '
                'takes the tip '
                f'past {VALIDITY_LIMIT:.0%} of the beam length)')


# steps in one product at most: its plan holds a row per step (the tip at each)
MAX_SPAN = 1000
# Derived limits stay this fraction inside the physical bounds: the bounds
# are one-mode estimates, and the measured faults lie within a few per cent.
SAFE_FRACTION = 0.8
# Derived limits of a rigid arm (nothing to bend): the parameters' range ends.
RIGID_MAX_VELOCITY = 1000.0    # rad/s
RIGID_MAX_TORQUE = 1e4         # N m


@dataclass(frozen=True)
class DerivedLimits:
    """The limits in force: the given ones, or for a 0 the scene's, with why."""

    limits: Limits
    velocity_derived: bool
    torque_derived: bool
    velocity_reason: str
    torque_reason: str
    rate_jump: float = math.inf    # rad/s, enforced with a derived max_velocity

    def describe(self) -> str:
        jump = (f'; a velocity command may jump the rate by at most '
                f'{shown_limit(self.rate_jump, 3)} rad/s'
                if self.velocity_derived and math.isfinite(self.rate_jump) else '')
        return (f'max_velocity {shown_limit(self.limits.max_velocity)} rad/s '
                f'({self.velocity_reason}{jump}); max_torque '
                f'{shown_limit(self.limits.max_torque)} N m ({self.torque_reason})')


def derive_limits(given: Limits, physics: PhysicalLimits) -> DerivedLimits:
    """
    Replace a limit of 0 by the scene's physical bound (an explicit value stays).

    max_velocity: SAFE_FRACTION of the first natural frequency without
    centrifugal stiffening (the linear model diverges at and above it);
    with stiffening the model stays bounded, and the derived limit is the
    first natural frequency of the beam at rest (faster spins are the
    stiffened model's, set max_velocity explicitly for them).  max_torque:
    SAFE_FRACTION of the torque-step bound (`PhysicalLimits.step_torque`).
    """
    velocity, torque = given.max_velocity, given.max_torque
    v_reason = t_reason = 'given'
    if velocity == 0.0:
        first = physics.first_frequency
        if not math.isfinite(first):
            velocity, v_reason = RIGID_MAX_VELOCITY, 'derived: a rigid arm, nothing to bend'
        elif math.isfinite(physics.critical_rate):
            velocity = SAFE_FRACTION * physics.critical_rate
            v_reason = (f'derived: {SAFE_FRACTION:g} of the first natural frequency '
                        f'{physics.critical_rate:.3g} rad/s; without centrifugal stiffening '
                        'the linear model diverges at and above it')
        else:
            velocity = first
            v_reason = (f'derived: the first natural frequency {first:.3g} rad/s of the beam '
                        'at rest; centrifugal stiffening keeps the model bounded beyond it, '
                        'set max_velocity to spin faster')
    if torque == 0.0:
        if not math.isfinite(physics.step_torque):
            torque, t_reason = RIGID_MAX_TORQUE, 'derived: a rigid arm, nothing to bend'
        else:
            torque = SAFE_FRACTION * physics.step_torque
            t_reason = (f'derived: {SAFE_FRACTION:g} of the torque step '
                        f'{physics.step_torque:.3g} N m that bends the tip to the '
                        f'{VALIDITY_LIMIT:.0%} validity limit of the linear model')
    return DerivedLimits(Limits(velocity, torque), given.max_velocity == 0.0,
                         given.max_torque == 0.0, v_reason, t_reason,
                         SAFE_FRACTION * physics.rate_jump)


def check_motion(profile: AngleProfile, now: float, hub_angle: float, hub_rate: float,
                 hub_acceleration: float, rate_jump: float, acceleration_step: float,
                 time_step: float = 0.0) -> None:
    """
    Refuse a profile whose motion from `now` the plant cannot take (issue: every drive).

    The angle must start where the hub is; every step of the rate (at
    receipt, at a knot, after the last point) is held to the rate jump a
    velocity command may make, and every step of the acceleration (a
    spline's knots, a ramp's ends) to the torque step's acceleration
    (PhysicalLimits): the same limits as the velocity and torque drives.
    Pieces that together last less than one time_step are one step to the
    plant, which sees the hub at step ends only: a rate ramp that short (a
    pair of points at a rate edge, planning/edges.py) is a rate jump, held
    to the rate jump bound across it, not an acceleration step.
    """
    angle = profile.angle(now)
    if abs(angle - hub_angle) > START_TOLERANCE:
        raise CommandRefused(
            f'trajectory puts the hub at {angle:g} rad at once, but it is at {hub_angle:g} rad '
            '(a jump in angle; start the trajectory from the hub, or give it time to get there)')
    times, pieces = profile.times, profile.coefficients
    rate, acceleration, at = hub_rate, hub_acceleration, now
    if now < profile.start + times[0]:      # the hub holds still until the profile starts
        _step_check(rate, 0.0, acceleration, 0.0, at, rate_jump, acceleration_step)
        rate, acceleration, at = 0.0, 0.0, profile.start + times[0]
    collapsed = 0.0     # s of short pieces since the last check
    for i, c in enumerate(pieces):
        start, end = profile.start + times[i], profile.start + times[i + 1]
        if end <= now or end == start:
            continue
        s0 = max(now - start, 0.0)
        if collapsed + (end - start - s0) < time_step:
            collapsed += end - start - s0
            continue
        collapsed = 0.0
        _step_check(rate, _poly_rate(c, s0), acceleration, _poly_acceleration(c, s0), at,
                    rate_jump, acceleration_step)
        h = times[i + 1] - times[i]
        rate, acceleration, at = _poly_rate(c, h), _poly_acceleration(c, h), end
    _step_check(rate, profile.final_rate, acceleration, 0.0, at, rate_jump, acceleration_step)


def _piece_at(profile: AngleProfile, t: float):
    """Return (coefficients, s) of the profile's piece at time t, for its derivatives."""
    tau = t - profile.start
    times = profile.times
    if tau < times[0] or tau >= times[-1]:
        return (0.0,), 0.0
    i = bisect_right(times, tau) - 1
    return profile.coefficients[i], tau - times[i]


def _step_check(rate, next_rate, acceleration, next_acceleration, at, rate_jump,
                acceleration_step):
    if abs(next_rate - rate) > rate_jump:
        raise CommandRefused(
            f'trajectory steps the hub rate by {abs(next_rate - rate):.3g} rad/s at {at:g} s, '
            f'more than the {rate_jump:.3g} rad/s a velocity command may jump: the impulse '
            f'would bend the tip past {VALIDITY_LIMIT:.0%} of the beam length (give the '
            'points velocities, or more time between them)')
    if abs(next_acceleration - acceleration) > acceleration_step:
        raise CommandRefused(
            f'trajectory steps the hub acceleration by {abs(next_acceleration - acceleration):.3g}'
            f' rad/s^2 at {at:g} s, more than {acceleration_step:.3g} rad/s^2 (the torque step '
            f'that bends the tip past {VALIDITY_LIMIT:.0%} of the beam length): give it more '
            'time, or accelerations')


def jtc_profile(msg, now: float, now_ns: int, stamp_ns: int, origin_ns: int, hub_angle: float,
                hub_rate: float, options: jtc.Options, max_velocity: float,
                keep_velocity: bool = False) -> AngleProfile:
    """
    Check a trajectory as joint_trajectory_controller does and plan it (sim/jtc.py).

    keep_velocity: after the last point hold its velocity (hub/trajectory)
    instead of its position (JTC's position command, the action).
    """
    try:
        jtc.validate(msg, now_ns, options)
        start = (stamp_ns - origin_ns) * 1e-9 if stamp_ns else now
        if start - now > MAX_START_AHEAD:
            raise CommandRefused(
                f'trajectory stamped {start - now:.4g} s ahead of the simulation clock, more '
                f"than {MAX_START_AHEAD:g} s: stamp it on the simulator's clock "
                '(use_sim_time with a free-running simulator) or 0 to start now')
        points = jtc.points_of(msg)
        profile = jtc.plan(points, start, now, hub_angle, hub_rate,
                           jtc.end_velocity(points) if keep_velocity else 0.0)
        for i, c in enumerate(profile.coefficients[:-1]):
            _check_rate(c, profile.times[i + 1] - profile.times[i], profile.times[i],
                        max_velocity)
    except (jtc.Refused, TrajectoryError) as err:
        raise CommandRefused(str(err)) from None
    return profile


class Drive:
    """Which command drives the hub, and its setpoint (see the module docstring)."""

    def __init__(self, mode: str = VELOCITY):
        # a torque-driven scene starts with its hub free (torque 0)
        self.mode = mode
        self.rate = 0.0
        self.torque = 0.0
        self.profile: AngleProfile | None = None
        self.commanded_at: float | None = None   # simulation time of the last streamed command
        self.timed_out = False
        self.timeouts = 0

    def command_velocity(self, rate: float, now: float) -> None:
        self.mode, self.rate, self.profile = VELOCITY, rate, None
        self.commanded_at, self.timed_out = now, False

    def command_torque(self, torque: float, now: float) -> None:
        self.mode, self.torque, self.profile = TORQUE, torque, None
        self.commanded_at, self.timed_out = now, False

    def command_trajectory(self, profile: AngleProfile) -> None:
        self.mode, self.profile = TRAJECTORY, profile
        self.commanded_at, self.timed_out = None, False

    def step(self, plant: Plant, t_next: float, timeout: float) -> None:
        """Advance the plant by one step ending at simulation time t_next."""
        if timeout > 0.0 and self.commanded_at is not None and not self.timed_out \
                and t_next - self.commanded_at > timeout:
            self.rate = self.torque = 0.0
            self.timed_out = True
            self.timeouts += 1
        mode = self.mode
        if mode is VELOCITY:
            plant.step_velocity(self.rate)
        elif mode is TORQUE:
            plant.step_torque(self.torque)
        else:
            profile = self.profile
            # a velocity step inside the step is taken where it falls, not averaged over it,
            # and a curved piece at its stage times (fourth order); a held one stays held
            pieces = profile.pieces(t_next - plant.time_step, t_next, smooth=True) \
                if plant.splits_steps else None
            if pieces is not None and (len(pieces) > 1 or isinstance(pieces[0], SmoothPiece)):
                plant.step_rates(pieces)
            else:
                plant.step_angle(profile.angle(t_next))
            # within rounding of the end counts as there (t_next is a sum of steps); no more:
            # a pair of points 1 ns after a step's end still moves the hub (planning/edges.py)
            if t_next >= profile.end - 1e-7 * plant.time_step:
                self.mode, self.rate, self.profile = VELOCITY, profile.final_rate, None

    def describe(self) -> str:
        if self.mode == VELOCITY:
            text = f'velocity {self.rate:g} rad/s'
        elif self.mode == TORQUE:
            text = f'torque {self.torque:g} N m'
        else:
            p = self.profile
            text = f'trajectory from {p.start:g} s to {p.end:g} s'
        return text + (' (command timed out)' if self.timed_out else '')


def _initial_mode(plant: Plant) -> str:
    return TORQUE if plant.scene.drive == 'torque' else VELOCITY


class Engine:
    """
    The plant, its drive and the simulation clock; commands go in through `command`.

    `origin_ns` is the stamp (ns) of simulation time 0: the wall-clock time
    of start-up when the node follows the wall clock, else 0.
    """

    def __init__(self, plant: Plant, limits: Limits, timeout: float = 0.0, origin_ns: int = 0):
        self.plant = plant
        self.physics = PhysicalLimits.of(plant, VALIDITY_LIMIT)
        self.limits = limits
        self.timeout = timeout      # s of simulation time a streamed command holds; 0 = forever
        self.origin_ns = origin_ns
        self.drive = Drive(_initial_mode(plant))
        # simulation time of the plant's step 0: grows when the plant is
        # rebuilt or reset, so the simulation clock never runs backwards
        self.offset = 0.0
        # steps the clock ran on with the state frozen, after a fault (`hold`)
        self.held = 0
        self.fault: str | None = None
        self.steps = 0
        self.accepted = 0           # commands accepted, resets included
        self.refused = 0
        self.last_refusal = ''
        self.reset_hint = 'a reset'   # how a user clears a fault, named in refusals
        self.sensors: Sensors | None = None
        self.jtc_options = jtc.Options()    # what a JTC command may be (sim/jtc.py)
        self._fit_sensors(None)
        self.linear_steps = 0       # steps taken through a transition matrix
        self.longest_product = 0    # the most steps one product took (MAX_SPAN at most)
        # off: every step plain, so a resimulation (single steps) repeats the run bit for bit
        self.several_at_once = True
        # N m s: the hub's angular impulse over every step taken, and (time, impulse) where
        # the present output interval began (`mean_torque`)
        self.impulse = 0.0
        self._interval = (0.0, 0.0)
        self._forget_hold()

    @property
    def limits(self) -> Limits:
        """Limits in force: the given ones, a 0 replaced by the scene's bound."""
        return self.derived.limits

    @limits.setter
    def limits(self, given: Limits) -> None:
        self.given_limits = given
        self.derived = derive_limits(given, self.physics)

    @property
    def time(self) -> float:
        return self.offset + (self.plant.state.step + self.held) * self.plant.time_step

    @property
    def clock_step(self) -> int:
        """Count the steps of the clock on the present plant: its state's, and those held."""
        return self.plant.state.step + self.held

    def time_at(self, step: int) -> float:
        """Give the simulation time of a step of the clock on the present plant (`clock_step`)."""
        return self.offset + step * self.plant.time_step

    def hold(self, count: int) -> None:
        """
        While stopped by a fault: the clock runs on `count` steps, the state stays as it is.

        A real drive keeps its clock and reports its frozen state until it
        is reset; the steps held are counted apart, so the times are those
        of the step grid however the holds are cut.
        """
        if self.fault is None:
            raise RuntimeError('hold is for a model stopped by a fault; step it otherwise')
        self.held += count

    def stamp_ns(self, step: int | None = None) -> int:
        """Stamp of the present simulation time (or of a step's), ns."""
        t = self.time if step is None else self.time_at(step)
        return self.origin_ns + int(round(t * 1e9))

    def step(self) -> bool:
        """One model step; False (and `fault` set) when the state left the model's validity."""
        plant, drive = self.plant, self.drive
        t_next = self.time + plant.time_step
        held = drive.mode is VELOCITY
        profile = drive.profile
        drive.step(plant, t_next, self.timeout)
        self.steps += 1
        self.impulse += plant.hub_torque * plant.time_step
        self._note_hold(_held_rate(held, drive, profile, t_next - plant.time_step, t_next,
                                   plant.time_step))
        fault = plant.validity()
        if fault is not None:
            self.fault = fault
            return False
        return True

    def mean_torque(self) -> float:
        """
        Give the hub torque's mean (N m) since `mark_interval`: the impulse over the time.

        What a sampled torque sensor with a hold reports, so that a rate
        jump's one-step impulse shows whatever the publish timing; over no
        time at all (start-up, a reset), the last step's torque.
        """
        start, impulse = self._interval
        span = self.time - start
        if span < 0.5 * self.plant.time_step:
            return self.plant.hub_torque
        return (self.impulse - impulse) / span

    def mark_interval(self) -> None:
        """Begin the interval of `mean_torque` here (the outputs were read)."""
        self._interval = (self.time, self.impulse)

    def _sensed_step(self) -> bool:
        """`step` for a scene with sensors: they observe every step's truth."""
        valid = Engine.step(self)
        self.sensors.observe(self.plant, self.steps, self.time)
        return valid

    def measurement(self) -> Measurement:
        """Return what the sensors deliver now: the true state when the scene has none."""
        if self.sensors is None:
            plant = self.plant
            return Measurement(plant.hub_angle, plant.hub_rate, plant.tip_deflection)
        return self.sensors.measure(self.steps)

    def _fit_sensors(self, previous: Sensors | None) -> None:
        """Sensors for the plant's scene and time step (compiled in: absent when off)."""
        scene = self.plant.scene
        if scene.sensors is None:
            self.sensors = None
            vars(self).pop('step', None)
            return
        self.sensors = Sensors(scene.sensors, self.plant.time_step, scene.seed, scene.source,
                               stream=previous)
        if previous is not None and previous.spec == scene.sensors:
            self.sensors.resume(previous)       # a model change is not the sensors' business
        else:
            self.sensors.restart(self.plant, self.steps, self.time)
        self.step = self._sensed_step

    def advance(self, count: int) -> bool:
        """
        Take `count` steps, several at once where the model is linear (module docstring).

        Returns False (and `fault` set) at the step where the state left the
        model's validity, exactly as `step` one by one would.
        """
        # the last step is a plain one unless the product can give its torque
        finishing = finishes(self.plant.model)
        while count > 0:
            span = self._linear_span(min(count if finishing else count - 1, MAX_SPAN))
            if span:
                if not self._advance_linear(span, finishing and span == count):
                    return False
                count -= span
                continue
            if not self.step():
                return False
            count -= 1
        return True

    # -- several steps at once ----------------------------------------------------
    def _forget_hold(self) -> None:
        self._hold_rate = None      # rate (rad/s) of the consecutive steps just taken
        self._hold_steps = 0
        self._segment = None        # HeldRate for that rate, once it has held long enough

    def _note_hold(self, rate) -> None:
        if rate is not None and rate == self._hold_rate:
            self._hold_steps += 1
        else:
            self._hold_rate, self._hold_steps = rate, (0 if rate is None else 1)

    @property
    def takes_products(self) -> bool:
        """
        Tell whether held stretches may go as products here at all.

        Not with sensors (they observe every step), a motor (its own
        dynamics are not held), the torque drive (not linear in the state),
        several_at_once off (a recording), a model without a momentum form
        (the product's impulse comes from it), or a model the size rule of
        model/transition.py leaves out (a rigid arm; a grid whose dense
        powers would stall the node at every new rate).
        """
        plant = self.plant
        return self.several_at_once and self.sensors is None and plant.motor is None \
            and self.drive.mode in (VELOCITY, TRAJECTORY) and takes_products(plant.model) \
            and plant.model.momentum_form is not None

    def _linear_span(self, limit: int) -> int:
        """Count the steps (at most `limit`) that may go as one product from here; 0 if none."""
        if limit < 2 or self._hold_steps == 0 or self.fault is not None \
                or not self.takes_products:
            return 0
        drive, plant = self.drive, self.plant
        dt, now = plant.time_step, self.time
        if drive.mode is VELOCITY:
            if drive.rate != self._hold_rate:
                return 0
            span = limit
            if self.timeout > 0.0 and drive.commanded_at is not None and not drive.timed_out:
                # the step that times the command out must be a plain one
                span = min(span, int((drive.commanded_at + self.timeout - now) / dt) - 1)
        else:       # a trajectory: takes_products leaves no other drive
            rate, segment_end = drive.profile.segment(now)
            if rate != self._hold_rate:
                return 0
            # up to one step before the knot: the step onto it is taken plainly
            span = min(limit, int((segment_end - now) / dt) - 1)
        if span < 2:
            return 0
        segment = self._segment
        if segment is None or segment.rate_si != self._hold_rate:
            # building costs about one step per unknown: only for a rate held that long
            if self._hold_steps < max(2 * plant.model.unknowns, 1):
                return 0
            segment = HeldRate(plant.model, plant.state,
                               self._hold_rate * plant.beam.time_scale)
            segment.rate_si = self._hold_rate
            self._segment = segment
        # counted as it would end a call, the dearer way
        return span if segment.pays_off(span, finishes(plant.model)) else 0

    def _advance_linear(self, span: int, finish: bool) -> bool:
        plant, drive = self.plant, self.drive
        dt = plant.time_step
        state = plant.state
        if drive.mode is VELOCITY:
            theta_prev, theta, rate = state.theta_prev, state.theta, drive.rate
            for _ in range(span):       # the plant's own arithmetic, so the angle is exact
                theta_prev, theta = theta, float(theta + rate * dt)
        else:
            # the times single steps would evaluate the profile at, to the last bit
            first = state.step + span - 2
            theta_prev = float(drive.profile.angle(self.offset + first * dt + dt))
            theta = float(drive.profile.angle(self.offset + (first + 1) * dt + dt))
        segment = self._segment
        start = segment.momentum(plant.model.flat_state(state))
        if not segment.advance(state, span, (theta_prev, theta), VALIDITY_LIMIT, finish):
            # find the very step that left validity, as single steps would
            for _ in range(span):
                if not self.step():
                    return False
            return True
        # the steps' torques summed: the momentum's change (model units) over the span
        change = segment.momentum(plant.model.flat_state(state)) - start
        self.impulse += change / plant.model.time_step * plant.beam.torque_scale * dt
        self.steps += span
        self.linear_steps += span
        self.longest_product = max(self.longest_product, span)
        self._hold_steps += span
        return True

    def command(self, kind: str, value=None, stamp_ns: int = 0) -> None:
        """
        Take a command in (module docstring), or refuse it: CommandRefused, nothing changed.

        `value` is the rate, the torque or the trajectory message; `stamp_ns`
        the trajectory's requested start (its header stamp; 0 = now).
        """
        try:
            self._accept(kind, value, stamp_ns)
        except CommandRefused as err:
            self.refused += 1
            self.last_refusal = f'{kind}: {err}'
            raise
        self.accepted += 1

    def _accept(self, kind, value, stamp_ns) -> None:
        if kind == RESET:
            self.reset()
            return
        if self.fault is not None:
            raise CommandRefused(f'the model is stopped ({self.fault}); '
                                 f'call {self.reset_hint} first')
        now = self.time
        derived = self.derived
        if kind == VELOCITY:
            if derived.velocity_derived:
                self.physics.check_velocity(value)
                rate = self._within(check_velocity, value, derived.velocity_reason)
                self.physics.check_rate_jump(rate, self.plant.hub_rate)
            else:
                rate = check_velocity(value, self.limits)
            self.drive.command_velocity(rate, now)
        elif kind == TORQUE:
            reason = derived.torque_reason if derived.torque_derived else None
            self.drive.command_torque(self._within(check_torque, value, reason), now)
        elif kind in (TRAJECTORY, JTC):
            # both as joint_trajectory_controller takes them (sim/jtc.py): the topic
            # as JTC's ~/joint_trajectory, the action's goals as its own
            reason = derived.velocity_reason if derived.velocity_derived else None
            profile = self._within(jtc_profile, value, reason, now, self.stamp_ns(), stamp_ns,
                                   self.origin_ns, self.plant.hub_angle, self.plant.hub_rate,
                                   self.jtc_options, self.limits.max_velocity,
                                   kind == TRAJECTORY)
            self._check_motion(profile, now)
            self.drive.command_trajectory(profile)
        else:
            raise ValueError(f'unknown command kind {kind!r}; one of {", ".join(COMMANDS)}')

    def _check_motion(self, profile: AngleProfile, now: float) -> None:
        """Hold a trajectory to the physical limits of every drive (see check_motion)."""
        derived, physics = self.derived, self.physics
        acceleration = 0.0
        if self.drive.mode is TRAJECTORY:
            p = self.drive.profile
            acceleration = _poly_acceleration(*_piece_at(p, now))
        jumps = derived.velocity_derived      # as for a velocity command
        check_motion(profile, now, self.plant.hub_angle, self.plant.hub_rate, acceleration,
                     derived.rate_jump if jumps else math.inf,
                     SAFE_FRACTION * physics.step_acceleration if jumps else math.inf,
                     self.plant.time_step)

    def _within(self, check, value, reason, *args):
        """Run a limit check; a refusal by a derived limit names its physical reason."""
        try:
            return check(value, *args) if args else check(value, self.limits)
        except CommandRefused as err:
            if reason is None or 'exceeds max_' not in str(err) and 'beyond max_' not in str(err):
                raise
            raise CommandRefused(f'{err} ({reason})') from None

    def replace_plant(self, new: Plant, physics: PhysicalLimits | None = None) -> None:
        """
        Continue on `new` (other grid, step, method or beam) from the present state.

        `physics`: `PhysicalLimits.of(new, VALIDITY_LIMIT)` if already
        computed (it solves for the first mode: tens of ms at N = 2000; a
        model rebuilt beside the running one brings it, sim/rebuild.py).

        The hub angle and rate carry over exactly.  With the same beam the
        deflection and its rate are taken onto the new grid along a smooth
        curve through the old one's (base.BeamMotion), so the beam keeps its
        shape and motion and its energy changes by the two discretizations'
        difference only (docs/robustness.md, issue 28 item 4).  With another beam
        (new scene) the old shape has no meaning there and the beam starts
        undeformed and at rest in the turning frame, which is a jolt if the
        hub is turning.
        """
        old = self.plant
        # the bending shape carries over; axial unknowns (extension) restart at rest
        motion = old.model.beam_motion(old.state) if new.scene == old.scene else None
        torque = old.hub_torque / new.beam.torque_scale
        state = new.model.resumed_state(old.hub_angle, old.hub_rate * new.beam.time_scale,
                                        torque, motion)
        self.offset = self.time
        self.held = 0
        new.state = state
        if new.motor is not None and old.motor is not None:
            new.motor.resume(old.motor)
        self.plant = new
        self._fit_sensors(self.sensors)
        self.physics = physics if physics is not None else PhysicalLimits.of(new, VALIDITY_LIMIT)
        self._forget_hold()
        self.limits = self.given_limits     # a derived limit follows the new scene

    def reset(self) -> None:
        """
        Hub at angle 0 and at rest, beam undeformed, drive at velocity 0; the clock runs on.

        Not counted as a command: `command(RESET)` is the counted way.
        """
        self.offset = self.time
        self.held = 0
        self.plant.reset()
        self.drive = Drive(_initial_mode(self.plant))
        self.fault = None
        if self.sensors is not None:
            self.sensors.restart(self.plant, self.steps, self.time)
        self.mark_interval()
        self._forget_hold()


def _held_rate(was_velocity, drive, profile, t, t_next, dt):
    """Return the rate (rad/s) a step from t to t_next held the hub at, or None."""
    if was_velocity:
        return drive.rate
    if profile is not None:
        rate, end = profile.segment(t)
        if t_next <= end + 1e-6 * dt and rate is not None:
            return rate
    return None
