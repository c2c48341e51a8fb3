"""
Engine.advance (several steps at once) against Engine.step one by one.

Same commands, same times; the two runs must agree to round-off (TOLERANCE,
relative to the peak of the compared signal), the hub angle and the step
count exactly, and the transition-matrix path must really have been taken
(else the comparison proves nothing).
"""
from builtin_interfaces.msg import Duration
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import MAX_PRODUCT_SIZE
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import MAX_SPAN
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

TOLERANCE = 1e-9
LIMITS = Limits(10.0, 10.0)
INTERVAL = 10          # steps per call, as at 100 Hz outputs and a 1 ms step


def engine(scene='thesis', timeout=0.0):
    return Engine(Plant(load_scene(f'scenes/{scene}.yaml'), 20, 1e-3), LIMITS, timeout)


def trajectory(points):
    msg = JointTrajectory()
    msg.joint_names = ['hub']
    for t, position in points:
        p = JointTrajectoryPoint()
        p.positions = [position]
        p.time_from_start = Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))
        msg.points.append(p)
    return msg


def run(e, script, total, chunk):
    """Step to `total` steps in calls of `chunk` (1 = Engine.step), commands on the way."""
    tips, angles, torques = [], [], []
    script = dict(script)
    done = 0
    while done < total:
        if done in script:
            kind, value = script[done]
            e.command(kind, value)
        upcoming = [s for s in script if s > done] + [total]
        n = min(chunk, min(upcoming) - done)
        if chunk == 1:
            assert e.step()
        else:
            assert e.advance(n)
        done += n
        tips.append(e.plant.tip_deflection)
        angles.append(e.plant.hub_angle)
        torques.append(e.plant.hub_torque)
    return np.array(tips), np.array(angles), np.array(torques), done


def compare(script, total, scene='thesis', timeout=0.0, interval=INTERVAL):
    single, several = engine(scene, timeout), engine(scene, timeout)
    ref = run(single, script, total, 1)
    got = run(several, script, total, interval)
    # the chunked run sampled at its call ends: pick the same steps from the single run
    ends = np.cumsum(_chunks(script, total, interval)) - 1
    assert several.plant.state.step == single.plant.state.step
    assert several.steps == single.steps
    for name, a, b in zip(('tip', 'angle', 'torque'), got[:3], ref[:3]):
        b = b[ends]
        scale = np.max(np.abs(b))
        assert scale > 0.0, name
        err = np.max(np.abs(a - b)) / scale
        assert err < TOLERANCE, f'{name}: differs by {err:.2e} of its peak'
    assert several.linear_steps > total // 2, 'the transition matrix was hardly used'
    assert single.linear_steps == 0
    return several


def _chunks(script, total, chunk):
    sizes, done = [], 0
    while done < total:
        upcoming = [s for s in script if s > done] + [total]
        n = min(chunk, min(upcoming) - done)
        sizes.append(n)
        done += n
    return sizes


@pytest.mark.parametrize('scene', ['thesis', 'fast_spin', 'coupled', 'damped'])
def test_held_velocities(scene):
    compare({0: (VELOCITY, 0.3), 700: (VELOCITY, -0.2), 1500: (VELOCITY, 0.0)}, 2400, scene)


def test_a_call_longer_than_one_product_takes_several():
    """A call of more than MAX_SPAN held steps is cut into products; the result is the same."""
    calls = 2 * MAX_SPAN + 500
    e = compare({0: (VELOCITY, 0.3), 60: (VELOCITY, 0.3)}, 60 + 2 * calls, interval=calls)
    assert e.linear_steps > 2 * MAX_SPAN
    # the products really were cut: the longest one took MAX_SPAN steps
    assert e.longest_product == MAX_SPAN


def test_a_command_timeout_falls_on_a_plain_step():
    e = compare({0: (VELOCITY, 0.3)}, 1500, timeout=0.8)
    assert e.drive.timed_out and e.drive.rate == 0.0


def test_a_trajectory_of_straight_pieces():
    msg = trajectory([(0.4, 0.04), (1.0, 0.04), (1.6, -0.02)])
    compare({0: (TRAJECTORY, msg)}, 2400)


def pair(scene, kind, value, steps):
    """Two engines given one command: one stepped `steps` times one by one, one advanced."""
    single, several = engine(scene), engine(scene)
    for e in (single, several):
        e.command(kind, value)
    for _ in range(steps):
        single.step()
    several.advance(steps)
    return single, several


def test_torque_drive_steps_one_by_one():
    single, several = pair('thesis', TORQUE, 0.02, 50)
    assert several.linear_steps == 0
    assert several.plant.state.v.tolist() == single.plant.state.v.tolist()


def test_a_fault_inside_a_span_stops_at_the_same_step():
    single, several = engine('thesis'), engine('thesis')
    steps = {}
    for name, e in (('single', single), ('several', several)):
        e.command(VELOCITY, 9.0)       # spun this fast the beam passes the validity limit
        ok = True
        while ok and e.steps < 20000:
            ok = e.step() if name == 'single' else e.advance(INTERVAL)
        steps[name] = e.steps
        assert e.fault is not None and 'validity limit' in e.fault
    assert steps['several'] == steps['single']


@pytest.mark.parametrize('method, plain_steps', [('hermite', 0), ('fd-staggered', 1)])
def test_which_models_end_an_interval_in_a_product(method, plain_steps):
    """Hermite gives the torque of a product step (finish_held_step); fd takes a plain one."""
    e = Engine(Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3, method), LIMITS)
    e.command(VELOCITY, 0.3)
    for _ in range(20):                 # long enough held for the product to be built
        assert e.advance(INTERVAL)
    before = e.linear_steps
    assert e.advance(INTERVAL)
    assert e.linear_steps - before == INTERVAL - plain_steps


def test_a_grid_too_fine_for_a_dense_product_steps_one_by_one():
    """A product of that size would stall the node at every new rate while it is built."""
    e = Engine(Plant(load_scene('scenes/thesis.yaml'), 200, 1e-3), LIMITS)
    assert 2 * e.plant.model.unknowns > MAX_PRODUCT_SIZE
    e.command(VELOCITY, 0.3)
    for _ in range(120):
        assert e.advance(INTERVAL)
    assert e.linear_steps == 0


def test_takes_products_says_when_held_stretches_may_go_as_products():
    # what the node's batches stop by (sim/schedule.py): it must agree with what advance does
    for e, drive, expected in ((engine(), (VELOCITY, 0.3), True),
                               (engine(), (TORQUE, 0.005), False),
                               (Engine(Plant(load_scene('scenes/thesis.yaml'), 200, 1e-3), LIMITS),
                                (VELOCITY, 0.3), False)):
        e.command(*drive)
        assert e.takes_products is expected
        for _ in range(120):
            assert e.advance(INTERVAL)
        assert (e.linear_steps > 0) is expected
    e = engine()
    e.several_at_once = False        # as a recording node sets it
    assert not e.takes_products


def test_a_rigid_arm_advances_as_single_steps_do():
    """Issue 28.1: the rigid scene has no beam unknowns; its held rate took an empty product."""
    single, several = pair('rigid', VELOCITY, 0.3, 20)
    for _ in range(50):         # held long enough for any product to be considered
        for _ in range(INTERVAL):
            assert single.step()
        assert several.advance(INTERVAL)
        assert several.plant.hub_angle == single.plant.hub_angle
        assert several.plant.hub_torque == single.plant.hub_torque
    assert several.steps == single.steps
    assert several.linear_steps == 0     # nothing to take as a product


CLOCKS = ('perf_counter', 'perf_counter_ns', 'monotonic', 'monotonic_ns', 'time', 'time_ns',
          'process_time', 'process_time_ns', 'thread_time', 'thread_time_ns')


@pytest.mark.parametrize('method', ['hermite', 'fd-staggered'])
def test_the_choice_of_arithmetic_reads_no_clock(monkeypatch, method):
    """Issue 22.1: a product is chosen by counting operations, so any machine takes the same."""
    import time

    def clock():
        raise AssertionError('a clock chose the arithmetic')

    e = Engine(Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3, method), LIMITS)
    for name in CLOCKS:
        monkeypatch.setattr(time, name, clock)
    e.command(VELOCITY, 0.3)
    for _ in range(40):
        assert e.advance(INTERVAL)
    assert e.linear_steps > 0
