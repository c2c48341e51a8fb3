"""
The motor between a command and the hub: torque limit, torque bandwidth, velocity loop.

The scene section (SI units, torques at the hub, after the gearbox):

    actuator:
      torque_limit: 0.5       # N m; the motor's peak torque (absent: none)
      bandwidth: 300.0        # Hz, the current loop as a first-order lag (absent: instant)
      velocity_loop:          # velocity commands through a PI loop (absent: the ideal rate)
        bandwidth: 8.0        # Hz, the loop's natural frequency on the rigid arm
        damping: 1.0          # its damping ratio

A torque command is clipped to the limit, then lagged (the lag of a clipped
command never exceeds the limit): tau' = (clip(u) - tau) / T, T = 1 / (2 pi f),
discretised exactly for a command held over the step.  A step applies the
lag's mean over it (its exact integral over the step), not its value at the
end: the end value would act half a step early, and the arm would trail the
command by T - h/2 and less, where a true lag delays it by T.  The velocity loop is
tuned on the rigid arm's inertia J, as one tunes a drive on the load it
sees: Kp = 2 zeta w J, Ki = w^2 J, w = 2 pi f, so the rigid arm's closed
loop is J s^2 + Kp s + Ki; its integrator stops at the torque limit
(anti-windup).  It measures the true hub rate of the last step (the motor's
own encoder, not the published sensors).

`ArmDrive` puts friction (hub.py) and the actuator between the plant's
commands and the model; the plant uses it only when the scene asks for one
of them, so an ideal arm runs the model's steps directly.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.model.hub import FrictionLaw
from flexbeam_sim.model.hub import HubFriction
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import read_section
from flexbeam_sim.model.params import reject_unknown

FIELDS = ('torque_limit', 'bandwidth', 'velocity_loop')
LOOP_FIELDS = ('bandwidth', 'damping')


@dataclass(frozen=True)
class VelocityLoop:
    bandwidth: float          # Hz
    damping: float = 1.0


@dataclass(frozen=True)
class Actuator:
    torque_limit: float = math.inf    # N m
    bandwidth: float = math.inf       # Hz; inf: the torque follows the command at once
    velocity_loop: VelocityLoop | None = None

    def describe(self) -> str:
        parts = []
        if math.isfinite(self.torque_limit):
            parts.append(f'torque limit {self.torque_limit:g} N m')
        if math.isfinite(self.bandwidth):
            parts.append(f'torque bandwidth {self.bandwidth:g} Hz')
        if self.velocity_loop is not None:
            parts.append(f'PI velocity loop {self.velocity_loop.bandwidth:g} Hz')
        return ', '.join(parts)


def actuator_from_mapping(section, source: str) -> Actuator:
    """Read the scene's `actuator` section; refusals name the field and the file."""
    read_section(section, FIELDS, 'actuator', source)
    values = {}
    for name in ('torque_limit', 'bandwidth'):
        if name in section:
            values[name] = _positive(section[name], f'actuator.{name}', source)
    loop = section.get('velocity_loop')
    if loop is not None:
        if not isinstance(loop, dict) or 'bandwidth' not in loop:
            raise ParameterError(f'{source}: actuator.velocity_loop must be a mapping with '
                                 'bandwidth (Hz) and optionally damping')
        reject_unknown(loop, LOOP_FIELDS, 'actuator.velocity_loop', source)
        bandwidth = _positive(loop['bandwidth'], 'actuator.velocity_loop.bandwidth', source)
        damping = _positive(loop.get('damping', 1.0), 'actuator.velocity_loop.damping', source)
        if bandwidth >= values.get('bandwidth', math.inf):
            raise ParameterError(
                f'{source}: actuator.velocity_loop.bandwidth {bandwidth:g} Hz must be below '
                f"actuator.bandwidth {values['bandwidth']:g} Hz (the torque loop it commands)")
        values['velocity_loop'] = VelocityLoop(bandwidth, damping)
    return Actuator(**values)


def _positive(value, field, source) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f'{source}: {field} must be a finite number > 0, got {value!r}')
    return float(value)


def lag_factor(bandwidth: float, time_step: float) -> float:
    """Share of the gap to the command a first-order lag closes in one held step."""
    return 1.0 - math.exp(-2.0 * math.pi * bandwidth * time_step)


def lag_mean_share(bandwidth: float, time_step: float) -> float:
    """
    Share of the gap to the command that the lag's mean over a held step still has.

    (1 - exp(-h/T)) T / h: the mean is clip(u) - share * (clip(u) - tau_start).
    """
    x = 2.0 * math.pi * bandwidth * time_step
    return -math.expm1(-x) / x


class ArmDrive:
    """
    The plant's commands through the actuator and friction, onto the model.

    Works on the plant's model and state (the plant may replace the state);
    SI in, the model's units out.
    """

    def __init__(self, plant, friction: HubFriction | None, actuator: Actuator | None):
        actuator = actuator or Actuator()
        beam, model = plant.beam, plant.model
        self.plant = plant
        self.actuator = actuator
        self.torque_scale = beam.torque_scale
        self.limit = actuator.torque_limit
        lagged = math.isfinite(actuator.bandwidth)
        self.alpha = lag_factor(actuator.bandwidth, plant.time_step) if lagged else 1.0
        self.mean_share = lag_mean_share(actuator.bandwidth, plant.time_step) if lagged else 0.0
        self.law = None
        if friction is not None:
            self.law = FrictionLaw.of(friction, beam.torque_scale, beam.time_scale,
                                      model.time_step)
        loop = actuator.velocity_loop
        if loop is not None:
            w = 2.0 * math.pi * loop.bandwidth
            self.kp = 2.0 * loop.damping * w * plant.scene.rigid_inertia
            self.ki = w * w * plant.scene.rigid_inertia
        self.reset()
        # compiled: each step runs only the pieces the scene has
        self._hub = self._with_friction if self.law is not None else self._frictionless
        if loop is not None:
            self.step_velocity, self.step_angle = self._loop_velocity, self._loop_angle
        else:
            self.step_velocity, self.step_angle = self._ideal_velocity, self._ideal_angle
            if self.law is None:
                self.step_angle = self._plain_angle

    def reset(self) -> None:
        self.torque = 0.0          # motor torque, N m (the lag's output at the step's end)
        self.integral = 0.0        # velocity loop's integral term, N m
        self.reference = None      # angle the velocity loop is tracking, while in step_angle

    def resume(self, old: 'ArmDrive') -> None:
        """Carry the motor's torque and loop state over from `old` (a rebuilt model)."""
        self.torque = max(-self.limit, min(self.limit, old.torque))
        self.integral = max(-self.limit, min(self.limit, old.integral))

    @property
    def friction_torque(self) -> float:
        """Friction torque on the hub over the last step, N m."""
        return 0.0 if self.law is None else self.law.torque * self.torque_scale

    # -- torque ----------------------------------------------------------------------
    def motor(self, command: float) -> float:
        """Return the torque the motor applies over the step: the lag's mean over it."""
        clipped = max(-self.limit, min(self.limit, command))
        gap = clipped - self.torque
        self.torque += self.alpha * gap
        return clipped - self.mean_share * gap

    def step_torque(self, command: float) -> None:
        self.reference = None
        self._hub(self.motor(command))

    def _frictionless(self, torque: float) -> None:
        plant = self.plant
        plant.model.step_torque(plant.state, torque / self.torque_scale)

    def _with_friction(self, torque: float) -> None:
        plant = self.plant
        plant.model.step_torque_with(plant.state, torque / self.torque_scale, self.law)

    # -- velocity: the PI loop ------------------------------------------------------
    def _loop(self, rate: float) -> float:
        error = rate - self.plant.hub_rate
        integral = self.integral + self.ki * error * self.plant.time_step
        self.integral = max(-self.limit, min(self.limit, integral))
        return self.kp * error + self.integral

    def _loop_velocity(self, rate: float) -> None:
        self.reference = None
        self._hub(self.motor(self._loop(rate)))

    def _loop_angle(self, theta_next: float) -> None:
        """Follow a prescribed angle through the loop: its rate is the reference."""
        start = self.plant.state.theta if self.reference is None else self.reference
        self.reference = theta_next
        self._hub(self.motor(self._loop((theta_next - start) / self.plant.time_step)))

    # -- velocity: the ideal rate -------------------------------------------------------
    def _ideal_velocity(self, rate: float) -> None:
        self.step_angle(self.plant.state.theta + rate * self.plant.time_step)

    def _plain_angle(self, theta_next: float) -> None:
        plant = self.plant
        plant.model.step_angle(plant.state, float(theta_next))

    def _ideal_angle(self, theta_next: float) -> None:
        """
        Prescribe the hub angle; the motor delivers what the friction does not.

        What the motion needs less the friction's share at rest, and that
        plus the friction it overcomes while moving.
        """
        plant = self.plant
        state, model = plant.state, plant.model
        rate = model.torque_rate(state, float(theta_next))
        needed = model.step_angle(state, float(theta_next))
        state.torque = needed - self.law.held(rate, needed)
