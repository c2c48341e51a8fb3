"""
Trajectory interpolation (sim/trajectory.py): joint_trajectory_controller's rule, no ROS.

The splines are checked against their defining conditions at the knots
(position, rate and acceleration, the latter two by finite differences of
the profile), and a smooth cubic trajectory is run through the engine to
show that it leaves no impulse in the hub torque, where the same positions
joined linearly do.
"""
import math

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.trajectory import build_profile
from flexbeam_sim.sim.trajectory import TrajectoryError
import pytest


def _rate(profile, t, h=1e-6):
    return (profile.angle(t + h) - profile.angle(t - h)) / (2 * h)


def _acceleration(profile, t, h=1e-4):
    return (profile.angle(t + h) - 2 * profile.angle(t) + profile.angle(t - h)) / (h * h)


TIMES = [0.5, 1.0, 2.0]
POSITIONS = [0.2, 0.5, 0.4]
VELOCITIES = [0.6, -0.1, 0.3]
ACCELERATIONS = [1.0, -2.0, 0.5]


def test_positions_only_are_joined_linearly_from_the_hub():
    p = build_profile(TIMES, POSITIONS, start=10.0, hub_angle=0.1)
    assert p.interpolation == 'linear'
    assert p.angle(10.0 + 0.25) == pytest.approx(0.15, abs=1e-12)   # halfway from the hub
    assert p.angle(10.0 + 1.5) == pytest.approx(0.45, abs=1e-12)
    assert p.angle(10.0 + 5.0) == pytest.approx(0.4, abs=1e-12)     # rests after the end
    assert p.angle(9.0) == pytest.approx(0.1, abs=1e-12)            # holds before the start


def test_positions_and_velocities_give_a_cubic_that_meets_both_at_every_point():
    p = build_profile(TIMES, POSITIONS, VELOCITIES, start=0.0, hub_angle=0.0, hub_rate=0.2)
    assert p.interpolation == 'cubic'
    assert _rate(p, 1e-3) == pytest.approx(0.2, abs=2e-3)            # from the hub's rate
    for t, q, v in zip(TIMES[:-1], POSITIONS, VELOCITIES):
        assert p.angle(t) == pytest.approx(q, abs=1e-12)
        assert _rate(p, t) == pytest.approx(v, abs=1e-5)             # no rate step at a knot
    assert p.final_rate == VELOCITIES[-1]
    assert p.angle(2.5) == pytest.approx(0.4 + 0.3 * 0.5, abs=1e-12)


def test_accelerations_too_give_a_quintic_that_meets_them():
    p = build_profile(TIMES, POSITIONS, VELOCITIES, ACCELERATIONS, start=0.0, hub_angle=0.0)
    assert p.interpolation == 'quintic'
    for t, q, v, a in zip(TIMES[:-1], POSITIONS, VELOCITIES, ACCELERATIONS):
        assert p.angle(t) == pytest.approx(q, abs=1e-12)
        assert _rate(p, t) == pytest.approx(v, abs=1e-5)
        assert _acceleration(p, t) == pytest.approx(a, abs=1e-3)
    assert p.coefficients[0][:3] == (0.0, 0.0, 0.0)   # from the hub at rest, no acceleration


def test_velocity_only_points_hold_each_velocity_until_the_next_point():
    p = build_profile([0.0, 1.0, 3.0], velocities=[0.5, -0.25, 0.0], start=0.0,
                      hub_angle=1.0)
    assert p.interpolation == 'velocity steps'
    assert p.angle(0.5) == pytest.approx(1.25, abs=1e-12)
    assert p.angle(2.0) == pytest.approx(1.5 - 0.25, abs=1e-12)
    assert p.angle(4.0) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize('kwargs, words', [
    ({'times': [0.0, 1.0], 'accelerations': [0.0, 1.0]}, 'neither positions nor velocities'),
    ({'times': [1.0, 2.0], 'positions': [0.1, 0.2], 'accelerations': [0.0, 1.0]},
     'accelerations without velocities'),
    ({'times': [1.0, 1.0], 'positions': [0.1, 0.2]}, 'increase strictly'),
    ({'times': [0.0], 'positions': [0.5]}, 'hub is at'),
    # rest to rest over 3 rad in 1 s: the cubic peaks at 4.5 rad/s between knots at rest
    ({'times': [1.0, 2.0], 'positions': [0.0, 3.0], 'velocities': [0.0, 0.0], 'max_velocity': 4.0},
     'beyond max_velocity'),
])
def test_points_that_make_no_motion_or_a_too_fast_one_are_refused(kwargs, words):
    kwargs.setdefault('max_velocity', math.inf)
    with pytest.raises(TrajectoryError, match=words):
        build_profile(kwargs.pop('times'), kwargs.pop('positions', None),
                      kwargs.pop('velocities', None), kwargs.pop('accelerations', None),
                      start=0.0, hub_angle=0.0, **kwargs)


def _hub_torques(profile, plant):
    engine = Engine(plant, Limits(max_velocity=10.0, max_torque=10.0))
    engine.drive.command_trajectory(profile)
    torques = []
    while engine.time < profile.end + 0.2:
        assert engine.step()
        torques.append(plant.hub_torque)
    return torques


def test_a_smooth_cubic_trajectory_leaves_no_impulse_in_the_hub_torque():
    # a raised-cosine turn sampled at 11 points, as a motion planner would send it
    angle, duration = 0.5, 2.0
    times = [duration * (i + 1) / 11 for i in range(11)]
    positions = [angle * (1 - math.cos(math.pi * t / duration)) / 2 for t in times]
    velocities = [angle * math.pi / duration * math.sin(math.pi * t / duration) / 2
                  for t in times]
    scene = load_scene('beam_thesis.yaml')
    dt = 1e-3
    cubic = build_profile(times, positions, velocities, start=0.0, hub_angle=0.0)
    linear = build_profile(times, positions, start=0.0, hub_angle=0.0)
    smooth = _hub_torques(cubic, Plant(scene, 20, dt))
    stairs = _hub_torques(linear, Plant(scene, 20, dt))
    # Oracle for "no impulse": the rigid arm's torque It * max|theta''|, with the
    # cubic's own acceleration (its knots add jumps in theta'', not in theta').
    peak_acc = max(abs(_acceleration(cubic, k * 1e-3)) for k in range(1, 2200))
    rigid = scene.beam.rigid_inertia * peak_acc
    assert max(map(abs, smooth)) < 2.0 * rigid
    # The linear joins jump in rate at every knot: each is an impulse of order Ih * dRate / dt.
    jump = min(abs(b - a) for a, b in zip(velocities, velocities[1:]))
    assert max(map(abs, stairs)) > scene.beam.hub_inertia * jump / dt / 4
    assert max(map(abs, stairs)) > 10 * max(map(abs, smooth))
