"""
Engine.command without ROS: what is accepted, what is refused; a refusal changes nothing.

Trajectories are plain objects with the fields of trajectory_msgs/JointTrajectory:
the engine reads a message field by field and imports no ROS.
"""
import math
from pathlib import Path
from types import SimpleNamespace

from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import RESET
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
import numpy as np
from pulses import pulse
import pytest

BEAM = load_beam(Path(__file__).resolve().parents[1] / 'config' / 'beam_thesis.yaml')
LIMITS = Limits(max_velocity=2.0, max_torque=1.0)


def engine(**kw):
    return Engine(Plant(BEAM), LIMITS, **kw)


def trajectory(times, velocities=(), positions=(), joint='hub'):
    def point(i, t):
        return SimpleNamespace(
            time_from_start=SimpleNamespace(sec=int(t), nanosec=int(round((t % 1) * 1e9))),
            velocities=[velocities[i]] if velocities else [],
            positions=[positions[i]] if positions else [], accelerations=[], effort=[])
    return SimpleNamespace(joint_names=[joint], points=[point(i, t) for i, t in enumerate(times)])


def state_of(e):
    s = e.plant.state
    return (e.time, e.drive.mode, e.drive.rate, e.drive.torque, e.drive.profile,
            s.theta, s.theta_prev, s.v.copy(), s.v_prev.copy())


def same(a, b):
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
               for x, y in zip(a, b))


def run(e, steps):
    for _ in range(steps):
        assert e.step(), e.fault


def test_velocity_and_torque_commands_select_the_mode():
    e = engine()
    e.command(VELOCITY, 0.5)
    run(e, 100)
    assert e.drive.mode == VELOCITY and e.plant.hub_rate == pytest.approx(0.5)
    e.command(TORQUE, 0.25)
    assert e.drive.mode == TORQUE and e.drive.torque == 0.25
    assert (e.accepted, e.refused) == (2, 0)


@pytest.mark.parametrize('kind, value, says', [
    (VELOCITY, math.nan, 'not finite'),
    (VELOCITY, -math.inf, 'not finite'),
    (VELOCITY, 2.5, 'max_velocity'),
    (TORQUE, 1.5, 'max_torque'),
    (TRAJECTORY, trajectory([0.0, 1.0], velocities=[0.3, 0.0], joint='elbow'),
     "Incoming joint 'elbow' doesn't match"),
    (TRAJECTORY, trajectory([]), 'Empty trajectory received'),
    (TRAJECTORY, trajectory([0.5, 0.2], velocities=[0.3, 0.0], positions=[0.1, 0.1]),
     'not strictly increasing'),
    (TRAJECTORY, trajectory([0.0, 1.0], velocities=[3.0, 0.0]),
     'allow_integration_in_goal_trajectories'),      # velocity-only: JTC's positions check
    (TRAJECTORY, trajectory([0.5, 1.0], positions=[0.5, 1.0], velocities=[3.0, 0.0]),
     'max_velocity'),
    (TRAJECTORY, trajectory([0.0, 1.0], positions=[0.5, 1.0]), 'puts the hub at'),
    (TRAJECTORY, trajectory([0.1, 1.0], positions=[1.0, 1.0]), 'beyond max_velocity'),
])
def test_a_refused_command_changes_nothing_and_says_why(kind, value, says):
    e = engine()
    e.command(VELOCITY, 0.4)
    run(e, 50)
    before = state_of(e)
    with pytest.raises(CommandRefused, match=says):
        e.command(kind, value)
    assert same(state_of(e), before)
    assert (e.accepted, e.refused) == (1, 1)
    assert e.last_refusal.startswith(f'{kind}: ') and says in e.last_refusal
    run(e, 50)
    assert e.plant.hub_rate == pytest.approx(0.4)


def test_unknown_kind_is_a_programming_error():
    with pytest.raises(ValueError, match='unknown command kind'):
        engine().command('jump', 1.0)


def test_trajectory_starts_at_its_stamp_or_at_once():
    origin = 1_700_000_000_000_000_000
    e = engine(origin_ns=origin)
    run(e, 100)                                   # t = 0.1 s
    e.command(TRAJECTORY, pulse((0.0, 0.2), (0.5, 0.0)), origin + 300_000_000)
    # planned from receipt (as JTC blends from the state there): its first point at the stamp
    assert e.drive.profile.start + e.drive.profile.times[1] == pytest.approx(0.3)
    run(e, 200)
    assert e.plant.hub_angle == 0.0               # at rest, where its first point is
    run(e, 201)                                   # its last pair ends 1 ns after 0.5 s
    assert e.plant.hub_angle == pytest.approx(0.1)
    assert e.drive.mode == VELOCITY and e.drive.rate == 0.0
    e.command(TRAJECTORY, pulse((0.0, 0.1), (0.5, 0.0), e.plant.hub_angle), 0)
    assert e.drive.profile.start == pytest.approx(e.time)      # zero: from now
    past = pulse((0.0, 0.1), (0.5, 0.0))
    past.header.stamp.sec, past.header.stamp.nanosec = divmod(origin + 1, 10**9)
    with pytest.raises(CommandRefused, match='ends in the past'):
        e.command(TRAJECTORY, past, origin + 1)


def test_a_fault_refuses_every_command_until_reset():
    e = engine()
    e.limits = Limits(max_velocity=50.0, max_torque=1.0)
    e.command(VELOCITY, 50.0)          # a jolt that bends the beam beyond the validity limit
    steps = 0
    while e.step():
        steps += 1
        assert steps < 10_000, 'no fault'
    assert 'validity limit' in e.fault
    stopped = e.time
    e.reset_hint = '/sim/reset'
    with pytest.raises(CommandRefused, match='the model is stopped.*call /sim/reset first'):
        e.command(VELOCITY, 0.1)
    assert e.time == stopped
    e.command(RESET)
    assert e.fault is None and e.time == stopped          # the clock runs on
    assert e.plant.hub_angle == 0.0 and e.drive.mode == VELOCITY and e.drive.rate == 0.0
    assert (e.accepted, e.refused) == (2, 1)
    run(e, 10)


def test_command_timeout_falls_back_to_rest_once():
    e = engine(timeout=0.05)
    e.command(VELOCITY, 0.5)
    run(e, 100)
    assert e.drive.rate == 0.0 and e.drive.timed_out and e.drive.timeouts == 1
    assert 'timed out' in e.drive.describe()
    e.command(VELOCITY, 0.5)
    assert not e.drive.timed_out


def test_stamp_follows_the_simulation_clock():
    e = engine(origin_ns=5)
    run(e, 3)
    assert e.stamp_ns() == 5 + 3_000_000
