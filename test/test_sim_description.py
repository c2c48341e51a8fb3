"""
The robot description (sim/description.py) alone, without ROS.

The URDF comes from the package's xacro with the scene's dimensions; the
beam joints computed from a centre line, put through the URDF by yourdfpy
(a URDF library of its own: the forward kinematics robot_state_publisher
does with KDL), must land every segment end on that centre line and the
tip link at its end, to round-off.
"""
import io
import math

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim import description
import numpy as np
import pytest
import yourdfpy

ROUND_OFF = 1e-12     # m: a few ulps of the arm's 0.86 m


def urdf(scene, segments, configuration=None):
    """
    Give the scene's URDF as yourdfpy reads it, posed at `configuration` (joint -> value).

    A fresh model for each pose: reposing one keeps a joint's previous
    transform where the new one is within yourdfpy's 1e-8 equality tolerance.
    """
    robot = yourdfpy.URDF.load(io.StringIO(description.robot_description(scene, segments)),
                               build_scene_graph=True, load_meshes=False)
    if configuration is not None:
        robot.update_cfg(configuration)
    return robot


def world_point(scene, angle, x, v):
    """Where the linear beam model puts its point x (deflected by v): the hub frame turned."""
    radial = scene.beam.hub_radius + x
    return np.array([math.cos(angle) * radial - math.sin(angle) * v,
                     math.sin(angle) * radial + math.cos(angle) * v])


def centre_line(length, tip, points):
    """Give a smooth deflection, clamped (v = v' = 0), `tip` at the end, and its rate."""
    x = np.linspace(0.0, length, points)
    s = x / length
    shape = s ** 2 * (3.0 - s) / 2.0
    return x, tip * shape, -3.0 * tip * shape


@pytest.mark.parametrize('segments', [0, 1, 7, 10, 40])
def test_the_urdf_has_the_hub_then_a_bend_and_a_stretch_per_segment(segments):
    scene = load_scene('scenes/thesis.yaml')
    robot = urdf(scene, segments)
    assert tuple(robot.actuated_joint_names) == description.joint_names(segments)
    assert robot.base_link == 'world'
    assert robot.joint_map['hub'].type == 'continuous'
    for i in range(1, segments + 1):
        assert robot.joint_map[f'beam_bend_{i}'].type == 'revolute'
        assert robot.joint_map[f'beam_stretch_{i}'].type == 'prismatic'
    assert 'tip_link' in robot.link_map and 'payload_link' not in robot.link_map


def test_the_masses_and_inertias_are_the_scenes():
    scene = load_scene('scenes/payload.yaml')
    beam = scene.beam
    robot = urdf(scene, 8)
    pieces = [robot.link_map[f'beam_{i}'].inertial for i in range(1, 9)]
    assert sum(p.mass for p in pieces) == pytest.approx(beam.density * beam.area * beam.length,
                                                        rel=1e-12)
    # the beam's inertia about the hub axis, from the pieces by the parallel axis theorem
    h = beam.length / 8
    about_hub = sum(p.inertia[2, 2] + p.mass * (beam.hub_radius + (i + 0.5) * h) ** 2
                    for i, p in enumerate(pieces))
    exact = beam.density * beam.area * ((beam.hub_radius + beam.length) ** 3
                                        - beam.hub_radius ** 3) / 3.0
    assert about_hub == pytest.approx(exact, rel=1e-3)      # the section's own izz is tiny
    assert robot.link_map['hub_link'].inertial.inertia[2, 2] == pytest.approx(beam.hub_inertia)
    payload = robot.link_map['payload_link'].inertial
    assert payload.mass == pytest.approx(scene.effects.payload_mass)
    assert payload.inertia[2, 2] == pytest.approx(scene.effects.payload_inertia)
    box = robot.link_map['beam_1'].visuals[0].geometry.box.size
    assert list(box) == pytest.approx([h, beam.thickness, beam.height])
    assert robot.link_map['hub_link'].visuals[0].geometry.cylinder.radius == beam.hub_radius


@pytest.mark.parametrize('segments, points', [(10, 21), (7, 21), (40, 201), (13, 301), (1, 5)])
def test_forward_kinematics_puts_each_segment_end_on_the_centre_line(segments, points):
    scene = load_scene('scenes/thesis.yaml')
    length = scene.beam.length
    x, v, rate = centre_line(length, 0.1 * length, points)    # at the validity limit
    angle = 2.345
    positions, _ = description.beam_joints(segments, length, x, v, rate)
    robot = urdf(scene, segments, dict(zip(description.joint_names(segments),
                                           [angle, *positions])))
    drawn_x, drawn_v = description.drawn(x, v)
    for i in range(1, segments + 1):
        end = robot.get_transform(f'beam_{i}_end', 'world')[:2, 3]
        at = i * length / segments
        expected = world_point(scene, angle, at, np.interp(at, drawn_x, drawn_v))
        assert np.abs(end - expected).max() < ROUND_OFF, i
    tip = robot.get_transform('tip_link', 'world')[:2, 3]
    assert np.abs(tip - world_point(scene, angle, length, v[-1])).max() < ROUND_OFF
    # without the stretch joints the tip would be short by the chords' excess
    short = dict(zip(description.joint_names(segments), [angle, *positions]))
    short.update({f'beam_stretch_{i}': 0.0 for i in range(1, segments + 1)})
    robot = urdf(scene, segments, short)
    fixed = robot.get_transform('tip_link', 'world')[:2, 3]
    assert np.hypot(*(fixed - tip)) == pytest.approx(
        description.rigid_chain_shortfall(segments, length, x, v), rel=1e-9)


def test_with_no_segments_the_beam_is_rigid_on_the_hub():
    scene = load_scene('scenes/thesis.yaml')
    robot = urdf(scene, 0, {'hub': 0.5})
    tip = robot.get_transform('tip_link', 'world')[:2, 3]
    assert np.abs(tip - world_point(scene, 0.5, scene.beam.length, 0.0)).max() < ROUND_OFF
    assert description.beam_joints(0, 1.0, [0, 1], [0, 0], [0, 0])[0].size == 0


def test_joint_velocities_are_the_time_derivatives_of_the_positions():
    length, dt = 0.762, 1e-7
    x, v, rate = centre_line(length, 0.05, 41)
    now, velocities = description.beam_joints(10, length, x, v, rate)
    later, _ = description.beam_joints(10, length, x, v + rate * dt, rate)
    assert velocities == pytest.approx((later - now) / dt, rel=1e-5, abs=1e-9)


def test_a_plants_joints_follow_its_beam():
    plant = Plant(load_scene('scenes/thesis.yaml'), grid_points=60)
    for _ in range(300):
        plant.step_velocity(2.0)
    x, v = plant.beam_shape()
    positions, _ = description.arm_joints(plant, 12)
    assert positions == pytest.approx(description.beam_joints(12, plant.beam.length, x, v,
                                                              np.zeros_like(x))[0], abs=0)
    assert np.abs(positions[0::2]).max() > 1e-4      # it did bend


def test_a_bad_segment_count_is_refused_with_its_range():
    scene = load_scene('scenes/thesis.yaml')
    for bad in (-1, 41, 2.5, True):
        with pytest.raises(ValueError, match='beam_segments must be an integer from 0 to 40'):
            description.robot_description(scene, bad)
