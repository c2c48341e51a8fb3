"""
The physical effects a scene switches on: read once, compiled into the model's units.

A scene's `effects` section and its tip `payload` (SI, as the file gives
them) are `SceneEffects`, which the scene holds; a model is compiled from
`Effects`, the same effects nondimensional (thesis eq. 3.2), which
`SceneEffects.compiled` gives.  SWITCHES is the one list of the on/off
effects of a flexible beam: the section is read, described, checked and
compiled from it, so a new switch is a row here and its terms in the
assemblies (fd.py, hermite.py).  OPTIONS, alike, is the one table of the
named choices of how an effect is modelled: each field's values, the
default first.

    effects:
      flexure: true                 # false: a rigid arm, no beam unknowns at all
      rotary_inertia: false         # Rayleigh beam
      rotary_inertia_form: consistent   # or thesis: adds 1/2 rho I (thetadot v')^2
      extension: false              # axial deflection, coupled to bending
      centrifugal_stiffening: false
      large_deflection: false       # geometrically exact beam (needs centrifugal_stiffening)
      damping_ratio: 0.0            # Kelvin-Voigt, as the first mode's damping ratio
    payload: {mass: 0.05, inertia: 2.0e-6}     # kg, kg m^2 about its centre
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
import math

from flexbeam_sim.model.params import BeamParameters
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import read_section
from flexbeam_sim.model.safe_yaml import describe_value

# the on/off effects, each a bool of both classes below; they need a flexible beam
SWITCHES = ('rotary_inertia', 'extension', 'centrifugal_stiffening', 'large_deflection')
# the named forms of an effect: field -> its values, the default first
# (rotary inertia: docs/numerics.md, "One rotary inertia")
OPTIONS = {'rotary_inertia_form': ('consistent', 'thesis')}
# which switch each option refines: an option off its default needs it on
OPTION_OF = {'rotary_inertia_form': 'rotary_inertia'}
FIELDS = ('flexure', *SWITCHES, *OPTIONS, 'damping_ratio')        # the `effects` section
PAYLOAD_FIELDS = ('inertia', 'mass')


@dataclass(frozen=True)
class Effects:
    """What a model is compiled from: the effects beyond simple flexure, nondimensional."""

    rotary_inertia: bool = False          # Rayleigh beam
    rotary_inertia_form: str = OPTIONS['rotary_inertia_form'][0]
    centrifugal_stiffening: bool = False
    extension: bool = False               # axial unknowns, coupled to bending
    large_deflection: bool = False        # geometrically exact beam (model/large_deflection.py)
    damping: float = 0.0                  # Kelvin-Voigt coefficient eta: C = eta K_bending
    payload_mass: float = 0.0             # m / (rho A L)
    payload_inertia: float = 0.0          # J / (rho A L^3)

    @property
    def has_payload(self) -> bool:
        return self.payload_mass > 0.0 or self.payload_inertia > 0.0


SIMPLE_FLEXURE = Effects()


@dataclass(frozen=True)
class SceneEffects:
    """A scene's effects as its file gives them (SI); off by default."""

    flexure: bool = True
    rotary_inertia: bool = False
    rotary_inertia_form: str = OPTIONS['rotary_inertia_form'][0]
    extension: bool = False
    centrifugal_stiffening: bool = False
    large_deflection: bool = False
    damping_ratio: float = 0.0
    payload_mass: float = 0.0       # kg
    payload_inertia: float = 0.0    # kg m^2

    def compiled(self, beam: BeamParameters, first_frequency: float | None = None) -> Effects:
        """
        Give the nondimensional effects a model of `beam` is compiled from.

        Damping needs the model's first natural frequency (nondimensional) to
        turn the ratio into eta = 2 zeta / w1.
        """
        rho_a_l = beam.density * beam.area * beam.length
        eta = 0.0
        if self.damping_ratio > 0.0:
            if first_frequency is None:
                raise ValueError("damping needs the model's first natural frequency")
            eta = 2.0 * self.damping_ratio / first_frequency
        return Effects(**{name: getattr(self, name) for name in (*SWITCHES, *OPTIONS)},
                       damping=eta,
                       payload_mass=self.payload_mass / rho_a_l,
                       payload_inertia=self.payload_inertia / (rho_a_l * beam.length ** 2))

    def undamped(self) -> 'SceneEffects':
        return replace(self, damping_ratio=0.0)

    @property
    def has_payload(self) -> bool:
        return self.payload_mass > 0.0 or self.payload_inertia > 0.0

    def describe(self) -> str:
        """Name what is on: 'rigid arm', or 'flexure' and each effect."""
        if not self.flexure:
            return 'rigid arm'
        on = [name for name in SWITCHES if getattr(self, name)]
        on += [f'{name} {getattr(self, name)}' for name, values in OPTIONS.items()
               if getattr(self, name) != values[0]]
        if self.damping_ratio:
            on.append(f'damping {self.damping_ratio:g}')
        if self.has_payload:
            on.append(f'payload {self.payload_mass:g} kg')
        return 'flexure' + ''.join(f' + {e}' for e in on)

    def check(self, source: str) -> None:
        """Refuse a combination that is not modelled, naming the field and the file."""
        if not self.flexure:
            needs_beam = [name for name in SWITCHES if getattr(self, name)] \
                + (['damping_ratio'] if self.damping_ratio else [])
            if needs_beam:
                raise ParameterError(f'{source}: effects.{needs_beam[0]} needs a flexible '
                                     'beam, but effects.flexure is false')
        for name, switch in OPTION_OF.items():
            if getattr(self, name) != OPTIONS[name][0] and not getattr(self, switch):
                raise ParameterError(f'{source}: effects.{name}: {getattr(self, name)} needs '
                                     f'effects.{switch}: true')
        refusal = large_deflection_refusal(self)
        if refusal is not None:
            raise ParameterError(f'{source}: {refusal}')
        if self.extension and self.rotary_inertia:
            raise ParameterError(f'{source}: effects.extension with effects.rotary_inertia is '
                                 'not modelled (the coupled model is Bernoulli-Euler)')


def large_deflection_refusal(effects) -> str | None:
    """Give why `effects` (either class) cannot have large_deflection on; None: they can."""
    if not effects.large_deflection:
        return None
    if effects.extension:
        return ('effects.large_deflection is an inextensible beam: it does not take '
                'effects.extension')
    if effects.rotary_inertia and effects.rotary_inertia_form != OPTIONS['rotary_inertia_form'][0]:
        return ('effects.large_deflection turns each section by its exact angle: it takes '
                'only effects.rotary_inertia_form: consistent')
    if not effects.centrifugal_stiffening:
        return ('effects.large_deflection contains centrifugal stiffening (the exact '
                'kinematics stiffen a spinning beam): set effects.centrifugal_stiffening: true')
    return None


def effects_from_mapping(effects, payload, source: str) -> SceneEffects:
    """Read a scene's `effects` and `payload` (None: none) sections; refusals name the field."""
    values = {}
    section = read_section(effects, FIELDS, 'effects', source)
    for key, value in section.items():
        if key == 'damping_ratio':
            values[key] = _number(value, 'effects.damping_ratio', source, below=1.0)
        elif key in OPTIONS:
            if not isinstance(value, str) or value not in OPTIONS[key]:
                raise ParameterError(f'{source}: effects.{key} must be one of '
                                     f'{", ".join(OPTIONS[key])}, got {describe_value(value)}')
            values[key] = value
        elif not isinstance(value, bool):
            raise ParameterError(f'{source}: effects.{key} must be true or false, '
                                 f'got {describe_value(value)}')
        else:
            values[key] = value
    if payload is not None:
        section = read_section(payload, PAYLOAD_FIELDS, 'payload', source,
                               'a mapping with mass and inertia')
        if 'mass' not in section:
            raise ParameterError(f'{source}: missing payload.mass')
        values['payload_mass'] = _number(section['mass'], 'payload.mass', source)
        values['payload_inertia'] = _number(section.get('inertia', 0.0), 'payload.inertia',
                                            source)
    scene_effects = SceneEffects(**values)
    scene_effects.check(source)
    return scene_effects


def _number(value, field, source, *, minimum=0.0, below=None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f'{source}: {field} must be a number, got {describe_value(value)}')
    if not math.isfinite(value) or value < minimum or (below is not None and value >= below):
        bound = f'in [{minimum:g}, {below:g})' if below is not None else f'>= {minimum:g}'
        raise ParameterError(f'{source}: {field} must be finite and {bound}, '
                             f'got {describe_value(value)}')
    return float(value)
