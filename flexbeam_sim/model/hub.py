"""
Hub friction: viscous and Coulomb, with a breakaway (static) torque.

The scene section (SI units):

    hub_friction:
      viscous: 2.0e-4     # N m s/rad, torque per unit hub rate
      coulomb: 0.01       # N m, while the hub slides
      breakaway: 0.015    # N m, to start a hub at rest (default: coulomb)

The friction is solved implicitly with the hub's own step, as a set-valued
law (Moreau's time stepping): in each step the hub's rate ahead w is an
affine function of the torque on it, w = a + k f (k the hub's compliance in
that step, from the model's bordered hub row), and f = -c w_mid - F sgn(w).
A hub at rest stays at rest, exactly, while the friction needed to hold it
stays within the breakaway torque; so there is no chatter about zero rate
and no event detection.  A hub whose slide would turn it back within the
step has come to rest inside it, and is held as a hub at rest (`grip`): it
sticks below breakaway wherever in the step its rate crossed zero.  The
viscous part takes the rate at the step's middle, (w + w_behind) / 2
(trapezoidal: second order, A-stable).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import read_section

FIELDS = ('viscous', 'coulomb', 'breakaway')


@dataclass(frozen=True)
class HubFriction:
    """Friction at the hub bearing and gearbox, SI units."""

    viscous: float = 0.0      # N m s/rad
    coulomb: float = 0.0      # N m, sliding
    breakaway: float = 0.0    # N m, static (>= coulomb)

    def describe(self) -> str:
        return (f'hub friction {self.coulomb:g} N m (breakaway {self.breakaway:g}), '
                f'{self.viscous:g} N m s/rad')


def friction_from_mapping(section, source: str) -> HubFriction:
    """Read the scene's `hub_friction` section; refusals name the field and the file."""
    read_section(section, FIELDS, 'hub_friction', source)
    values = {name: _non_negative(section.get(name, 0.0), f'hub_friction.{name}', source)
              for name in ('viscous', 'coulomb')}
    breakaway = _non_negative(section.get('breakaway', values['coulomb']),
                              'hub_friction.breakaway', source)
    if breakaway < values['coulomb']:
        raise ParameterError(f'{source}: hub_friction.breakaway {breakaway:g} N m is below '
                             f"hub_friction.coulomb {values['coulomb']:g} N m (a hub would "
                             'start more easily than it slides)')
    return HubFriction(breakaway=breakaway, **values)


def _non_negative(value, field, source) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0.0:
        raise ParameterError(f'{source}: {field} must be a finite number >= 0, got {value!r}')
    return float(value)


class FrictionLaw:
    """
    The friction of one scene in the model's units, for one time step.

    `viscous`, `coulomb` and `breakaway` are nondimensional (torque in units
    of the model's torque scale, time in its time unit); `time_step` too.
    """

    def __init__(self, viscous: float, coulomb: float, breakaway: float, time_step: float):
        self.viscous = viscous
        self.coulomb = coulomb
        # a hub that grips less at rest than it rubs while sliding would chatter about
        # zero rate; a HubFriction made in code with no breakaway means the Coulomb torque
        self.breakaway = max(breakaway, coulomb)
        self.time_step = time_step
        self.torque = 0.0       # friction torque on the hub in the last step

    @classmethod
    def of(cls, friction: HubFriction, torque_scale: float, time_scale: float,
           time_step: float) -> 'FrictionLaw':
        """From SI: a torque scale (N m per unit), a time scale (s per unit)."""
        return cls(friction.viscous / (torque_scale * time_scale), friction.coulomb / torque_scale,
                   friction.breakaway / torque_scale, time_step)

    def __call__(self, state, theta_free: float, compliance: float):
        """
        Hub angle at the next level and the friction torque over the step.

        theta_free: where the hub would be without friction; compliance:
        d theta_next / d torque in this step (the model's bordered row).
        """
        dt = self.time_step
        rate_behind = (state.theta - state.theta_prev) / dt
        k = compliance / dt                      # rate ahead per unit torque
        half_c = 0.5 * self.viscous
        # rate ahead with the viscous torque of the rate behind, before Coulomb
        free = (theta_free - state.theta) / dt - k * half_c * rate_behind
        # sliding on against its motion: the rate ahead is free - k Fc sgn(rate_behind)
        coulomb = -math.copysign(self.coulomb, rate_behind)
        if self.grip(rate_behind, free + k * coulomb) is None:
            rate = (free + k * coulomb) / (1.0 + k * half_c)
        elif abs(free) <= k * self.breakaway:
            rate = 0.0
            coulomb = -free / k                  # what holds the hub, within its grip
        else:
            coulomb = -math.copysign(self.coulomb, free)
            rate = (free + k * coulomb) / (1.0 + k * half_c)
        self.torque = coulomb - half_c * (rate + rate_behind)
        return state.theta + rate * dt, self.torque

    def grip(self, rate: float, rate_sliding: float) -> float | None:
        """
        Return the most the friction may hold the hub with in this step, or None.

        rate: the hub's rate before the step; rate_sliding: its rate after a
        step sliding on against that motion.  None: it slides on (it still
        turns the same way).  A hub at rest, or one that comes to rest
        within the step (sliding on would turn it back), is held by up to
        the breakaway torque: it stops at the zero crossing inside the step
        and then starts as a hub at rest does, whatever the crossing's phase
        (a velocity-level complementarity, solved for the step's end).
        """
        if rate != 0.0 and rate_sliding * rate > 0.0:
            return None
        return self.breakaway

    def held(self, rate: float, torque: float) -> float:
        """
        Return the friction on a hub moved at a prescribed `rate`.

        The motion needs `torque` on the hub: at rest the friction supplies
        as much of it as it can, the motor the rest.
        """
        if rate == 0.0:
            self.torque = max(-self.breakaway, min(self.breakaway, torque))
        else:
            self.torque = -self.viscous * rate - math.copysign(self.coulomb, rate)
        return self.torque
