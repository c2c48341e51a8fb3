"""
The parameters a fit may adjust: one table, how each reads and writes a scene.

Two kinds.  A *scale* parameter lives in the scene and changes the
simulation: the fit works on log(value / start), so it stays positive and
its steps are relative; its interval is relative too.  An *offset* (a
sensor bias) adds to one recorded signal after the simulation: it costs no
simulation, and its Jacobian column is known.  A parameter is in a fit only
when the start scene has the part it belongs to (no friction section, no
friction to fit) and its start value is not 0 (a scale of 0 stays 0).

`hint` says which maneuver would pin the parameter down when a recording
cannot (docs/identify.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
import math
from typing import Callable

from flexbeam_sim.model.sensors import Noise
from flexbeam_sim.model.sensors import SensorSpec


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    label: str
    kind: str                       # 'scale' or 'offset'
    get: Callable                   # scene -> value (scale) or scene -> start (offset)
    put: Callable                   # (scene, value) -> scene
    present: Callable               # scene -> bool
    hint: str
    signal: str = ''                # an offset's signal


def with_damping(scene, ratio: float):
    """Give `scene` with the structural damping ratio `ratio` (its effects otherwise kept)."""
    return replace(scene, effects=replace(scene.effects, damping_ratio=ratio))


def _beam(name):
    return (lambda s: getattr(s.beam, name),
            lambda s, v: replace(s, beam=replace(s.beam, **{name: float(v)})))


def _friction(name):
    def put(scene, value):
        f = scene.hub_friction
        if name == 'coulomb':     # the breakaway keeps its ratio to the sliding friction
            ratio = f.breakaway / f.coulomb
            return replace(scene, hub_friction=replace(f, coulomb=float(value),
                                                       breakaway=float(value) * ratio))
        return replace(scene, hub_friction=replace(f, **{name: float(value)}))
    return (lambda s: getattr(s.hub_friction, name), put,
            lambda s: s.hub_friction is not None and getattr(s.hub_friction, name) > 0.0)


def _put_actuator_bandwidth(scene, value):
    return replace(scene, actuator=replace(scene.actuator, bandwidth=float(value)))


def _sensors(scene) -> SensorSpec:
    return scene.sensors if scene.sensors is not None else SensorSpec()


def _put_bias(name):
    def put(scene, value):
        spec = _sensors(scene)
        noise = replace(getattr(spec, name), bias=float(value))
        return replace(scene, sensors=replace(spec, **{name: noise}))
    return put


def _bias(name):
    return lambda s: getattr(_sensors(s), name).bias


PARAMETERS = (
    Parameter('youngs_modulus', 'Pa', "Young's modulus (bending stiffness EI over I)", 'scale',
              *_beam('youngs_modulus'), lambda s: s.effects.flexure,
              'any maneuver that leaves the beam vibrating; the free vibration after it '
              'gives the first frequency'),
    Parameter('density', 'kg/m^3', 'beam density (beam inertia)', 'scale',
              *_beam('density'), lambda s: s.effects.flexure,
              'record the hub torque (joint_states effort) or drive the hub by torque: with '
              'the hub angle prescribed the tip sees only EI / (rho A)'),
    Parameter('hub_inertia', 'kg m^2', 'hub inertia', 'scale',
              *_beam('hub_inertia'), lambda s: s.beam.hub_inertia > 0.0,
              'hub accelerations with the hub torque recorded, or a torque-driven maneuver'),
    Parameter('damping_ratio', '1', 'structural damping (first mode ratio)', 'scale',
              lambda s: s.effects.damping_ratio, lambda s, v: with_damping(s, float(v)),
              lambda s: s.effects.flexure and s.effects.damping_ratio > 0.0,
              'a longer free vibration after a stop (many periods of the first mode)'),
    Parameter('friction_viscous', 'N m s/rad', 'hub viscous friction', 'scale',
              *_friction('viscous'),
              'constant-rate moves at two or more rates, with the hub torque recorded'),
    Parameter('friction_coulomb', 'N m', 'hub Coulomb friction (breakaway in proportion)',
              'scale', *_friction('coulomb'),
              'slow moves in both directions, with the hub torque recorded'),
    Parameter('actuator_bandwidth', 'Hz', 'torque loop bandwidth (time constant 1/(2 pi f))',
              'scale', lambda s: s.actuator.bandwidth, _put_actuator_bandwidth,
              lambda s: s.actuator is not None and math.isfinite(s.actuator.bandwidth),
              'torque steps or fast reversals with the hub torque recorded at the model '
              'step rate (a lag shorter than a sample period does not show)'),
    Parameter('tip_bias', '', 'tip sensor bias', 'offset', _bias('tip_deflection'),
              _put_bias('tip_deflection'), lambda s: True,
              'a stretch at rest before the maneuver', signal='tip'),
    Parameter('rate_bias', 'rad/s', 'hub rate sensor bias', 'offset', _bias('hub_rate'),
              _put_bias('hub_rate'), lambda s: True,
              'a stretch at rest before the maneuver', signal='hub_rate'),
    Parameter('angle_offset', 'rad', 'hub angle zero (encoder offset; not a scene field)',
              'offset', lambda s: 0.0, lambda s, v: s, lambda s: True,
              'a stretch at rest before the maneuver', signal='hub_angle'),
)
BY_NAME = {p.name: p for p in PARAMETERS}


def without_noise(spec: SensorSpec, delay_steps: int | None = None) -> SensorSpec:
    """Give the sensor timing alone: sample rate and delay, no noise, bias or counts."""
    return SensorSpec(rate=spec.rate,
                      delay_steps=spec.delay_steps if delay_steps is None else delay_steps,
                      counts_per_revolution=0, hub_rate=Noise(), tip_deflection=Noise())
