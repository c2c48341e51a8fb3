"""
The arm as a ROS robot: its URDF, made from the scene, and its joints, from the deformed beam.

The URDF comes from the package's urdf/flexbeam.urdf.xacro (the joints and
links are described there) with every dimension taken from the scene, so one
scene file describes both the simulation and the robot that
robot_state_publisher turns into TF.  The beam is `segments` rigid pieces of
length h = L / segments, each joined to the previous by a revolute joint
(`beam_bend_i`) and ended by a prismatic one (`beam_stretch_i`).

Why a prismatic joint per segment: the beam models are linear, so a point
at distance x along the undeformed beam is drawn, and published in the
beam marker, at (r0 + x, v(x)) in the hub's frame; the chord between two
such points at x and x + h is sqrt(h^2 + dv^2), longer than h by about
dv^2 / (2 h).  A chain of pieces of fixed length h would fall short of
the centre line by the sum of those, growing to the tip (docs/ros_usage.md
gives the measured figures); with the stretch joints every segment end is
on the centre line, to round-off.

The centre line is the one the beam marker draws (`drawn`): the model's
points, thinned to at most DRAWN_POINTS by linear interpolation; segment
ends are interpolated on it, so they are on the marker's line strip.

No ROS here: xacro is a plain Python package (and a ROS package of the
same name on a ROS install).
"""
from __future__ import annotations

import functools
import threading

from flexbeam_sim.model.scene import Scene
from flexbeam_sim.paths import config_dir
from flexbeam_sim.sim.engine import HUB_JOINT
import numpy as np

# A drawing needs no more vertices than this to look smooth (the marker's
# cost grows with them; docs/architecture.md).
DRAWN_POINTS = 41
DEFAULT_SEGMENTS = 10
MAX_SEGMENTS = 40       # one per drawn interval: more would add no shape
_XACRO_LOCK = threading.Lock()    # xacro keeps its state in module globals


def xacro_file():
    """Return the path of urdf/flexbeam.urdf.xacro (installed share, else the source tree)."""
    return config_dir().parent / 'urdf' / 'flexbeam.urdf.xacro'


def joint_names(segments: int) -> tuple[str, ...]:
    """Give the moving joints in joint_states order: the hub, then bend and stretch per segment."""
    names = [HUB_JOINT]
    for i in range(1, segments + 1):
        names += [f'beam_bend_{i}', f'beam_stretch_{i}']
    return tuple(names)


def check_segments(segments) -> int:
    """Return `segments` as an int in 0 … MAX_SEGMENTS, else raise ValueError saying why."""
    if isinstance(segments, bool) or not isinstance(segments, int) \
            or not 0 <= segments <= MAX_SEGMENTS:
        raise ValueError(f'beam_segments must be an integer from 0 to {MAX_SEGMENTS}, '
                         f'got {segments!r}')
    return segments


def xacro_arguments(scene: Scene, segments: int) -> dict[str, str]:
    """Give the xacro arguments that describe `scene` with `segments` pieces."""
    beam = scene.beam
    # thickness and height are optional in a beam file (drawing only): a
    # square section of the beam's area stands in for a missing one
    thickness = beam.thickness or (beam.area / beam.height if beam.height else beam.area ** 0.5)
    height = beam.height or beam.area / thickness
    values = {
        'segments': check_segments(segments), 'length': beam.length,
        'hub_radius': beam.hub_radius, 'hub_inertia': beam.hub_inertia,
        'density': beam.density, 'area': beam.area, 'thickness': thickness, 'height': height,
        'payload_mass': scene.effects.payload_mass,
        'payload_inertia': scene.effects.payload_inertia}
    return {name: repr(value) for name, value in values.items()}


def robot_description(scene: Scene, segments: int) -> str:
    """Give the URDF of `scene` with `segments` beam pieces, as xacro makes it."""
    import xacro
    arguments = xacro_arguments(scene, segments)
    with _XACRO_LOCK:
        doc = xacro.process_file(str(xacro_file()), mappings=arguments)
        return doc.toprettyxml(indent='  ')


def drawn(x: np.ndarray, *values: np.ndarray, points: int = DRAWN_POINTS):
    """
    Thin a centre line to at most `points` points, linearly interpolated.

    `x` is the distance from the clamp (increasing, clamp and tip included);
    each of `values` (deflection, its rate) is given at x.  Returns x and the
    values at the drawn points: the beam marker's vertices.
    """
    x = np.asarray(x, dtype=float)
    if len(x) <= points:
        return (x, *(np.asarray(v, dtype=float) for v in values))
    thinned = np.linspace(x[0], x[-1], points)
    return (thinned, *(np.interp(thinned, x, v) for v in values))


def beam_joints(segments: int, length: float, x, v, rate) -> tuple[np.ndarray, np.ndarray]:
    """
    Give the beam joints' positions and velocities (bend_1, stretch_1, bend_2, ...).

    `x`, `v`, `rate`: the centre line in the hub's frame (m from the clamp,
    deflection m, its rate m/s).  Segment i runs from the centre line's
    point at (i - 1) h to the one at i h, h = length / segments; its angle
    to the hub's x axis is phi_i = atan2(dv_i, h), its bend joint turns it
    by phi_i - phi_(i-1) from the previous one (phi_0 = 0: the clamp), and
    its stretch joint takes up the chord's excess c_i - h.  The velocities
    are the time derivatives of those for the given rate.
    """
    if segments == 0:
        return np.zeros(0), np.zeros(0)
    x, v, rate = drawn(x, v, rate)
    h, ends = _segment_ends(segments, length)
    v_ends, rate_ends = np.interp(ends, x, v), np.interp(ends, x, rate)
    dv, drate = v_ends[1:] - v_ends[:-1], rate_ends[1:] - rate_ends[:-1]
    chord = np.hypot(h, dv)
    phi = np.arctan2(dv, h)
    phi_rate = h * drate / (chord * chord)
    positions = np.empty(2 * segments)
    velocities = np.empty(2 * segments)
    positions[0::2] = phi
    positions[2::2] -= phi[:-1]
    positions[1::2] = chord - h
    velocities[0::2] = phi_rate
    velocities[2::2] -= phi_rate[:-1]
    velocities[1::2] = dv * drate / chord
    return positions, velocities


@functools.lru_cache(maxsize=16)
def _segment_ends(segments: int, length: float) -> tuple[float, np.ndarray]:
    """Give the segment length and the segment ends along the beam (read only: shared)."""
    h = length / segments
    ends = np.arange(segments + 1) * h
    ends.flags.writeable = False
    return h, ends


def arm_joints(plant, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Give `beam_joints` of a model.plant.Plant's present beam (SI units)."""
    motion = plant.model.beam_motion(plant.state)
    length = plant.beam.length
    return beam_joints(segments, length, motion.position * length, motion.deflection * length,
                       motion.rate * (length / plant.beam.time_scale))


def rigid_chain_shortfall(segments: int, length: float, x, v) -> float:
    """
    Give how far a chain of fixed-length pieces would leave the tip from the centre line (m).

    What the stretch joints take up: the same bend angles with every piece
    h long put the tip sum(c_i - h) short along the pieces.  For the docs'
    bound; the URDF has the stretch joints.
    """
    if segments == 0:
        return 0.0
    x, v = drawn(x, v)
    ends = np.linspace(0.0, length, segments + 1)
    dv = np.diff(np.interp(ends, x, v))
    h = length / segments
    phi = np.arctan2(dv, h)
    exact = np.array([length, np.interp(length, x, v)])
    rigid = h * np.array([np.cos(phi).sum(), np.sin(phi).sum()])
    return float(np.hypot(*(exact - rigid)))
