"""
Scenes: what is in the world and which physical effects are on.

A scene file (YAML, config/scenes/) names the beam and hub (a `beam_file`
relative to the scene, or inline `beam` and `hub` sections as in
config/beam_thesis.yaml), an optional tip `payload`, how the hub is
`drive`n (`velocity` or `torque`), and the `effects`:

    beam_file: ../beam_thesis.yaml
    drive: velocity
    effects: {rotary_inertia: true}     # the fields: effects.py

The scene holds its effects and payload as one `effects.SceneEffects`
(effects.py reads them and states the fields); the model is compiled
from the effects that are on and only from those (`effects.Effects`,
rigid.RigidModel).  A plain beam file is a scene too: simple
flexure, velocity drive.

What a real arm adds to the beam has its own sections, each off when
absent: `hub_friction` (hub.py), `actuator` (actuator.py), `sensors` and
the noise's `seed` (sensors.py); docs/arm_effects.md lists the fields.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
from pathlib import Path

from flexbeam_sim.model.actuator import Actuator
from flexbeam_sim.model.actuator import actuator_from_mapping
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import effects_from_mapping
from flexbeam_sim.model.effects import SceneEffects
from flexbeam_sim.model.hub import friction_from_mapping
from flexbeam_sim.model.hub import HubFriction
from flexbeam_sim.model.params import beam_from_mapping
from flexbeam_sim.model.params import BeamParameters
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import plausibility
from flexbeam_sim.model.params import read_yaml
from flexbeam_sim.model.params import reject_unknown
from flexbeam_sim.model.safe_yaml import describe_value
from flexbeam_sim.model.sensors import seed_from
from flexbeam_sim.model.sensors import sensors_from_mapping
from flexbeam_sim.model.sensors import SensorSpec
from flexbeam_sim.paths import config_dir

DEFAULT_SCENE = 'beam_thesis.yaml'

DRIVES = ('velocity', 'torque')
_TOP = ('name', 'description', 'beam_file', 'beam', 'hub', 'payload', 'drive', 'effects',
        'hub_friction', 'actuator', 'sensors', 'seed')


@dataclass(frozen=True)
class Scene:
    beam: BeamParameters
    name: str = 'thesis'
    drive: str = 'velocity'
    effects: SceneEffects = SceneEffects()      # and the payload
    hub_friction: HubFriction | None = None
    actuator: Actuator | None = None
    sensors: SensorSpec | None = None
    seed: int = 0                   # of the sensors' noise
    source: str = '<scene>'
    # implausible but possible values, each with its reason (the node logs them)
    warnings: tuple = field(default=(), compare=False)

    @classmethod
    def from_beam(cls, beam: BeamParameters, **effects) -> 'Scene':
        """Give a scene of `beam` with the effects named (SceneEffects' fields), the rest off."""
        return cls(beam=beam, effects=SceneEffects(**effects))

    def compiled_effects(self, first_frequency: float | None = None) -> Effects:
        """Return the nondimensional effects (SceneEffects.compiled)."""
        return self.effects.compiled(self.beam, first_frequency)

    def undamped(self) -> 'Scene':
        """Give the scene with damping off: what the planner and the first mode see."""
        return replace(self, effects=self.effects.undamped())

    @property
    def rigid_inertia(self) -> float:
        """Return the inertia (kg m^2) of the undeformed arm about the hub, payload included."""
        arm = self.beam.hub_radius + self.beam.length
        return self.beam.rigid_inertia + self.effects.payload_mass * arm ** 2 \
            + self.effects.payload_inertia

    def describe(self) -> str:
        real = [part.describe() for part in (self.hub_friction, self.actuator, self.sensors)
                if part is not None]
        return f'{self.name}: {self.effects.describe()}, {self.drive}-driven hub' \
            + ''.join(f'; {r}' for r in real)


def resolve_scene(value) -> Path:
    """Return a scene path as given, else relative to the package's config/ ('' = thesis beam)."""
    path = Path(value or DEFAULT_SCENE).expanduser()
    if path.is_absolute() or path.exists():
        return path
    packaged = config_dir() / path
    if packaged.exists():
        return packaged
    raise ParameterError(
        f"scene file '{value}' not found (looked in {Path.cwd()} and {config_dir()})")


def load_scene(value) -> Scene:
    """
    Read a scene file; every refusal names the field and the file.

    The scene is a path, or a name in the package's config/, e.g.
    'scenes/fast_spin.yaml'.
    """
    path = resolve_scene(value)
    data = read_yaml(path, 'scene file')
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: a scene is a mapping (see config/scenes/thesis.yaml), '
                             f'this file holds {describe_value(data)}')
    source = str(path)
    reject_unknown(data, _TOP, '', source)
    beam = _beam(data, path)
    scene = Scene(beam=beam, name=_text(data, 'name', path.stem, source), source=source,
                  warnings=tuple(plausibility(beam)))
    _text(data, 'description', '', source)
    drive = data.get('drive', 'velocity')
    if not isinstance(drive, str) or drive not in DRIVES:
        raise ParameterError(f"{source}: drive must be one of {', '.join(DRIVES)}, "
                             f'got {describe_value(drive)}')
    scene = replace(scene, drive=drive)
    scene = replace(scene, effects=effects_from_mapping(data.get('effects', {}),
                                                        data.get('payload'), source))
    scene = replace(scene, **_arm(data, source))
    _check_combination(scene)
    return scene


def _beam(data, path: Path) -> BeamParameters:
    source = str(path)
    if 'beam_file' in data:
        if 'beam' in data or 'hub' in data:
            raise ParameterError(
                f'{source}: give either beam_file or beam and hub sections, not both')
        if not isinstance(data['beam_file'], str):
            raise ParameterError(f'{source}: beam_file must be a path, '
                                 f"got {describe_value(data['beam_file'])}")
        beam_path = (path.parent / data['beam_file']).resolve()
        try:
            beam_data = read_yaml(beam_path, 'beam file')
        except ParameterError as err:
            raise ParameterError(f'{source}: beam_file: {err}') from None
        return beam_from_mapping(beam_data, str(beam_path))
    return beam_from_mapping({'beam': data.get('beam'), 'hub': data.get('hub')}, source)


def _text(data, key, default, source) -> str:
    value = data.get(key, default)
    if not isinstance(value, str) or len(value) > 200:
        raise ParameterError(f'{source}: {key} must be a text of at most 200 characters, '
                             f'got {describe_value(value)}')
    return value


def _arm(data, source) -> dict:
    """Read the sections of what a real arm adds: friction, actuator, sensors."""
    values = {}
    if data.get('hub_friction') is not None:
        values['hub_friction'] = friction_from_mapping(data['hub_friction'], source)
    if data.get('actuator') is not None:
        values['actuator'] = actuator_from_mapping(data['actuator'], source)
    if data.get('sensors') is not None:
        values['sensors'] = sensors_from_mapping(data['sensors'], source)
    if 'seed' in data:
        values['seed'] = seed_from(data['seed'], source)
    return values


def _check_combination(scene: Scene) -> None:
    if scene.drive == 'torque' and scene.beam.hub_inertia == 0.0 and not scene.effects.flexure:
        # with no flexure the arm is one body; it still has the beam's inertia,
        # but a massless hub driving a rigid arm is almost certainly a typo
        raise ParameterError(f'{scene.source}: drive is torque but hub.inertia is 0 on a '
                             'rigid arm')
    if scene.effects.large_deflection and scene.hub_friction is not None:
        raise ParameterError(f'{scene.source}: hub_friction with effects.large_deflection is '
                             'not modelled (the geometrically exact beam has no hub law)')
