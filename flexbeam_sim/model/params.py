"""
Beam and hub parameters in SI units, and their nondimensional form.

The thesis works in nondimensional variables (thesis eq. 3.2): lengths in units of
the beam length L, time in units of L/c with c = sqrt(E/rho) the bar wave
speed.  The numerical core works in those units; everything a user sees
(YAML files, ROS topics) is SI.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields
import math
from pathlib import Path

from flexbeam_sim.model import safe_yaml
from flexbeam_sim.model.safe_yaml import describe_value


class ParameterError(ValueError):
    """A parameter is missing or invalid; the message names it and its file."""


@dataclass(frozen=True)
class BeamParameters:
    """A uniform beam clamped radially to a rigid hub, in SI units."""

    density: float          # rho, kg/m^3
    youngs_modulus: float   # E, Pa
    length: float           # L, m
    area: float             # A, m^2
    second_moment: float    # I, m^4 (bending in the plane of rotation)
    hub_inertia: float      # Ih, kg m^2
    hub_radius: float       # r0, m
    thickness: float = 0.0  # b, m, in the bending direction (drawing only)
    height: float = 0.0     # h, m (drawing only)

    def __post_init__(self):
        positive = ('density', 'youngs_modulus', 'length', 'area', 'second_moment')
        non_negative = ('hub_inertia', 'hub_radius', 'thickness', 'height')
        for f in fields(self):
            value = getattr(self, f.name)
            shown = describe_value(value)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ParameterError(f'{f.name} must be a number, got {shown}')
            if not math.isfinite(value):
                raise ParameterError(f'{f.name} must be finite, got {shown}')
            if f.name in positive and value <= 0.0:
                raise ParameterError(f'{f.name} must be positive, got {shown}')
            if f.name in non_negative and value < 0.0:
                raise ParameterError(f'{f.name} must not be negative, got {shown}')

    @property
    def time_scale(self) -> float:
        """Seconds per nondimensional time unit, L / sqrt(E/rho)."""
        return self.length / math.sqrt(self.youngs_modulus / self.density)

    @property
    def torque_scale(self) -> float:
        """Newton metres per nondimensional torque unit, A E L."""
        return self.area * self.youngs_modulus * self.length

    @property
    def mass(self) -> float:
        return self.density * self.area * self.length

    @property
    def rigid_inertia(self) -> float:
        """Return the inertia of the undeformed arm, It = Ih + rho A int (r0+x)^2 dx."""
        r0, L = self.hub_radius, self.length
        return self.hub_inertia + self.density * self.area * ((r0 + L) ** 3 - r0 ** 3) / 3.0

    def nondimensional(self) -> 'NondimensionalBeam':
        rho_a_l3 = self.density * self.area * self.length ** 3
        return NondimensionalBeam(
            slenderness=self.second_moment / (self.area * self.length ** 2),
            hub_inertia=self.hub_inertia / rho_a_l3,
            hub_radius=self.hub_radius / self.length,
        )


@dataclass(frozen=True)
class NondimensionalBeam:
    """
    The three numbers that define the simple-flexure problem (thesis eq. 3.2).

    slenderness is the thesis's I* = I/(A L^2); the first natural frequency
    of the clamped beam is beta_1^2 sqrt(I*) in units of 1/time_scale.
    """

    slenderness: float   # I*
    hub_inertia: float   # Ih*
    hub_radius: float    # r0*

    @property
    def rigid_inertia(self) -> float:
        r0 = self.hub_radius
        return self.hub_inertia + ((r0 + 1.0) ** 3 - r0 ** 3) / 3.0


def beam_from_mapping(data, source: str = '<mapping>') -> BeamParameters:
    """Build BeamParameters from a mapping with 'beam' and 'hub' sections."""
    if not isinstance(data, dict):
        raise ParameterError(f"{source}: expected a mapping with 'beam' and 'hub' sections")
    beam = _section(data, 'beam', source)
    hub = _section(data, 'hub', source)
    known_beam = {'density', 'youngs_modulus', 'length', 'area', 'second_moment',
                  'thickness', 'height'}
    known_hub = {'inertia', 'radius'}
    read_section(beam, sorted(known_beam), 'beam', source)
    read_section(hub, sorted(known_hub), 'hub', source)
    values = {}
    for key in ('density', 'youngs_modulus', 'length', 'area', 'second_moment'):
        values[key] = _required(beam, key, 'beam', source)
    for key in ('thickness', 'height'):
        if key in beam:
            values[key] = beam[key]
    values['hub_inertia'] = _required(hub, 'inertia', 'hub', source)
    values['hub_radius'] = _required(hub, 'radius', 'hub', source)
    try:
        beam = BeamParameters(**values)
    except ParameterError as err:
        raise ParameterError(f'{source}: {_yaml_name(str(err))}') from None
    for key, (low, high, unit, too_low, too_high) in LIMITS.items():
        value = getattr(beam, key)
        if not low <= value <= high:
            why = too_low if value < low else too_high
            raise ParameterError(f'{source}: beam.{key} {value:g} {unit} is not physical: {why} '
                                 f'(accepted: {low:g} to {high:g} {unit})')
    return beam


def load_beam(path) -> BeamParameters:
    """Read beam and hub parameters from a YAML file (see config/beam_thesis.yaml)."""
    return beam_from_mapping(read_yaml(Path(path), 'beam file'), str(path))


def read_yaml(path, what: str):
    """Read a bounded YAML file (safe_yaml: regular, small, shallow); refuse as ParameterError."""
    try:
        return safe_yaml.load(path, what)
    except safe_yaml.FileRefused as err:
        raise ParameterError(str(err)) from None


# Values outside these ranges are not a material or a beam on a hub; a typo
# of units is the usual cause.  (low, high, unit, reason below, reason above)
LIMITS = {
    'density': (1.0, 3.0e4, 'kg/m^3', 'no solid is lighter than 1 (an aerogel)',
                'no solid is denser than osmium'),
    'youngs_modulus': (1.0e3, 1.3e12, 'Pa', 'no solid is softer than 1 kPa (a soft gel)',
                       'no solid is stiffer than diamond'),
    'length': (1.0e-4, 1.0e3, 'm', 'lengths are in metres', 'lengths are in metres'),
    'area': (1.0e-12, 10.0, 'm^2', 'areas are in m^2', 'areas are in m^2'),
}


def plausibility(beam: BeamParameters) -> list:
    """Warnings for values a real arm may have but that are more likely a typo."""
    warnings = []
    if beam.length > 20.0:
        warnings.append(f'beam.length {beam.length:g} m is long for a hub-driven arm: '
                        'lengths are in metres (was it typed in mm?)')
    radius_of_gyration = math.sqrt(beam.second_moment / beam.area)
    if radius_of_gyration > 0.1 * beam.length:
        warnings.append(f'the beam is not slender (sqrt(I/A) = {radius_of_gyration:.3g} m, more '
                        f'than a tenth of its length {beam.length:g} m): beam theory fails')
    if beam.thickness and beam.height:
        ratio = beam.thickness * beam.height / beam.area
        if not 0.5 <= ratio <= 2.0:
            warnings.append(f'beam.thickness x beam.height is {ratio:.3g} times beam.area: '
                            'one of them is likely in other units')
    if not 500.0 <= beam.density <= 2.3e4:
        warnings.append(f'beam.density {beam.density:g} kg/m^3 is outside the range of '
                        'structural materials (500 to 23000)')
    if not 1.0e8 <= beam.youngs_modulus <= 1.2e12:
        warnings.append(f'beam.youngs_modulus {beam.youngs_modulus:g} Pa is outside the range of '
                        'structural materials (1e8 to 1.2e12): is it in Pa?')
    return warnings


def _section(data, name, source):
    section = data.get(name)
    if not isinstance(section, dict):
        raise ParameterError(f"{source}: missing section '{name}'")
    return section


def _required(section, key, section_name, source):
    if key not in section:
        raise ParameterError(f'{source}: missing {section_name}.{key}')
    value = section[key]
    if isinstance(value, str):
        # YAML reads 'nan' and '1e-3' without a dot as strings; accept numeric text.
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(f'{source}: {section_name}.{key} must be a number, '
                                 f'got {describe_value(value)}') from None
    return value


def read_section(section, known, prefix: str, source: str, shape: str | None = None) -> dict:
    """
    Give a file's mapping section, or refuse it: not a mapping, or a field outside `known`.

    The one check every section of a scene makes.  `shape` says what the
    section must be (default: a mapping of the known fields).
    """
    if not isinstance(section, dict):
        shape = shape or 'a mapping of ' + ', '.join(known)
        raise ParameterError(f'{source}: {prefix} must be {shape}')
    reject_unknown(section, known, prefix, source)
    return section


def reject_unknown(section, known, prefix: str, source: str) -> None:
    """
    Refuse a mapping's first key outside `known`, naming it and the known ones.

    `prefix` is the section ('' at a file's top level); `known` is listed
    in the order given.  Keys need not be strings (YAML allows others).
    """
    unknown = sorted((safe_yaml.key_name(k) for k in section if k not in known), key=str)
    if unknown:
        name = f'{prefix}.{unknown[0]}' if prefix else f"'{unknown[0]}'"
        raise ParameterError(f"{source}: unknown field {name} (known: {', '.join(known)})")


_YAML_NAMES = {'hub_inertia': 'hub.inertia', 'hub_radius': 'hub.radius'}


def _yaml_name(message: str) -> str:
    """Name a parameter the way the YAML file spells it."""
    first, _, rest = message.partition(' ')
    return f"{_YAML_NAMES.get(first, 'beam.' + first)} {rest}"
