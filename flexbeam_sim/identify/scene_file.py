"""
A scene written back as YAML, every field spelled as model/scene.py reads it.

The fitted scene holds the beam and hub inline (the fit changes them, so a
beam_file would no longer be the arm); `load_scene` reads the text back to
an equal Scene (test/test_identify_scene_file.py).
"""
from __future__ import annotations

import math

from flexbeam_sim.model.effects import OPTIONS
from flexbeam_sim.model.effects import SWITCHES
import yaml


def _number(value: float) -> float:
    return float(value)     # written in full (repr): it reads back to the same double


def scene_mapping(scene) -> dict:
    """Give the scene's fields as the mapping a scene file holds."""
    beam = scene.beam
    data = {'name': scene.name,
            'beam': {k: _number(getattr(beam, k)) for k in (
                'density', 'youngs_modulus', 'length', 'area', 'second_moment')},
            'hub': {'inertia': _number(beam.hub_inertia), 'radius': _number(beam.hub_radius)},
            'drive': scene.drive}
    for k in ('thickness', 'height'):
        if getattr(beam, k):
            data['beam'][k] = _number(getattr(beam, k))
    on = scene.effects
    if on.has_payload:
        data['payload'] = {'mass': _number(on.payload_mass),
                           'inertia': _number(on.payload_inertia)}
    effects = {'flexure': on.flexure}
    for k in SWITCHES:
        if getattr(on, k):
            effects[k] = True
    for k, values in OPTIONS.items():
        if getattr(on, k) != values[0]:
            effects[k] = getattr(on, k)
    if on.damping_ratio:
        effects['damping_ratio'] = _number(on.damping_ratio)
    data['effects'] = effects
    if scene.hub_friction is not None:
        f = scene.hub_friction
        data['hub_friction'] = {'viscous': _number(f.viscous), 'coulomb': _number(f.coulomb),
                                'breakaway': _number(f.breakaway)}
    if scene.actuator is not None:
        a, section = scene.actuator, {}
        if math.isfinite(a.torque_limit):
            section['torque_limit'] = _number(a.torque_limit)
        if math.isfinite(a.bandwidth):
            section['bandwidth'] = _number(a.bandwidth)
        if a.velocity_loop is not None:
            section['velocity_loop'] = {'bandwidth': _number(a.velocity_loop.bandwidth),
                                        'damping': _number(a.velocity_loop.damping)}
        data['actuator'] = section
    if scene.sensors is not None:
        s, section = scene.sensors, {}
        if math.isfinite(s.rate):
            section['rate'] = _number(s.rate)
        if s.delay_steps:
            section['delay_steps'] = int(s.delay_steps)
        if s.counts_per_revolution:
            section['hub_angle'] = {'counts_per_revolution': int(s.counts_per_revolution)}
        for name in ('hub_rate', 'tip_deflection'):
            noise = getattr(s, name)
            section[name] = {'noise': _number(noise.noise), 'bias': _number(noise.bias)}
        data['sensors'] = section
        data['seed'] = int(scene.seed)
    return data


def scene_text(scene, comments=()) -> str:
    """Give the scene file's text, `comments` as its first lines."""
    head = ''.join(f'# {line}\n' if line else '#\n' for line in comments)
    return head + yaml.safe_dump(scene_mapping(scene), sort_keys=False,
                                 default_flow_style=False)
