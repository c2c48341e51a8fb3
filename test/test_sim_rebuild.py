"""
The model rebuilt beside the running one (sim/rebuild.py), without ROS.

The synchronous check refuses what the full build refuses, and is cheap;
the worker builds, the newest request wins, a failure comes back as a
reason; a stall across a swap shows in the pacing figures.  Builds that
must be held or must fail are real functions passed to the Rebuilder (its
`build` argument), not mocks of anything.
"""
import threading
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.pacing import BATCH_BUDGET
from flexbeam_sim.sim.pacing import Pacer
from flexbeam_sim.sim.status import ERROR
from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Settings
from flexbeam_sim.sim.status import StatusReport
from flexbeam_sim.sim.status import WARN
import pytest
from wall_clock import Wall

SETTINGS = {'scene': DEFAULT_SCENE, 'grid_points': 20, 'time_step': 1e-3, 'method': 'hermite',
            'accuracy_target': 0.0, 'accuracy_horizon': 6.0, 'max_velocity': 0.0,
            'max_torque': 0.0, 'command_timeout': 0.0, 'frame_id': 'world'}


def settings(**changes):
    return {**SETTINGS, **changes}


def full_build_problem(values):
    try:
        sim_settings.build_plant(values)
    except ValueError as err:
        return str(err)
    return None


@pytest.mark.parametrize('changes, says', [
    ({'method': 'thesis', 'grid_points': 999}, 'even N'),
    ({'method': 'thesis', 'grid_points': 7}, 'even N'),
    ({'method': 'thesis', 'scene': 'scenes/coupled.yaml'}, 'simple flexure only'),
    ({'method': 'fd-ghost', 'scene': 'scenes/coupled.yaml'}, 'staggered grid'),
    ({'method': 'bogus'}, 'unknown method'),
    ({'scene': '/no/such/scene.yaml'}, '/no/such/scene.yaml'),
    ({'scene': 'scenes/noisy_sensors.yaml', 'time_step': 0.05}, 'sensors.rate'),
])
def test_the_check_refuses_what_the_full_build_refuses(changes, says):
    values = settings(**changes)
    problem = rebuild.check(values)
    assert problem is not None and says in problem, problem
    assert full_build_problem(values) == problem


@pytest.mark.parametrize('changes', [
    {'grid_points': 2000}, {'grid_points': 1999}, {'method': 'thesis', 'grid_points': 1000},
    {'method': 'fd-staggered', 'scene': 'scenes/coupled.yaml', 'grid_points': 1000},
    {'scene': 'scenes/damped.yaml', 'grid_points': 200}, {'scene': 'scenes/rigid.yaml'},
])
def test_the_check_passes_what_the_full_build_builds_and_is_cheap(changes):
    values = settings(**changes)
    compiled = []       # the cells of every plant the check compiles: its work, counted

    def plant(scene, grid_points, *args):
        compiled.append(grid_points)
        return Plant(scene, grid_points, *args)
    assert rebuild.check(values, plant=plant) is None
    built, physics = rebuild.build(values)
    assert built.grid_points == values['grid_points'] and physics.first_frequency > 0
    # one probe of N's parity, however large N: the full build is left to the worker
    assert compiled == [rebuild.probe_cells(values['grid_points'])]
    assert compiled[0] <= rebuild.PROBE_CELLS and compiled[0] % 2 == values['grid_points'] % 2


def test_probe_cells_keep_the_parity_of_n():
    assert [rebuild.probe_cells(n) for n in (5, 6, 8, 9, 10, 2000, 1999)] == [5, 6, 8, 7, 8, 8, 7]


class Gate:
    """A build function that waits until released, then builds (or raises) for real."""

    def __init__(self, fail=None):
        self.fail = fail
        self.released = {}
        self.started = []

    def release(self, n):
        self.released.setdefault(n, threading.Event()).set()

    def __call__(self, values):
        n = values['grid_points']
        self.started.append(n)
        assert self.released.setdefault(n, threading.Event()).wait(30.0), f'N = {n} held'
        if self.fail is not None and n == self.fail:
            raise MemoryError('cannot allocate the stage factors')
        return rebuild.build(values)


def wait_for(predicate, timeout=30.0):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, 'timed out'
        time.sleep(0.002)


def test_a_build_is_handed_over_once_with_its_time():
    builder = rebuild.Rebuilder()
    asked = builder.request(settings(grid_points=40), 1.5)
    assert builder.wanted is asked and asked.sim_time == 1.5
    assert builder.wait(60.0)
    built = builder.take()
    assert built.request is asked and built.error == '' and built.seconds > 0
    assert built.plant.grid_points == 40 and built.physics.first_frequency > 0
    assert builder.take() is None and builder.wanted is None


def test_the_newest_request_wins_and_the_older_build_is_discarded():
    gate = Gate()
    builder = rebuild.Rebuilder(gate)
    builder.request(settings(grid_points=30), 0.1)
    wait_for(lambda: gate.started == [30])
    builder.request(settings(grid_points=40), 0.2)
    newest = builder.request(settings(grid_points=50), 0.3)
    assert builder.take() is None          # nothing is finished
    gate.release(30)
    wait_for(lambda: gate.started == [30, 50])     # 40 was superseded before it started
    assert builder.take() is None and builder.wanted is newest
    gate.release(50)
    assert builder.wait(60.0)
    built = builder.take()
    assert built.request is newest and built.plant.grid_points == 50
    assert builder.discarded == 1


def test_a_finished_build_not_taken_is_discarded_by_a_newer_request():
    builder = rebuild.Rebuilder()
    builder.request(settings(grid_points=30), 0.1)
    assert builder.wait(60.0)
    newest = builder.request(settings(grid_points=40), 0.2)
    assert builder.wait(60.0)
    built = builder.take()
    assert built.request is newest and built.plant.grid_points == 40
    assert builder.discarded == 1


def test_a_build_of_the_model_the_newest_asks_for_is_kept():
    gate = Gate()
    builder = rebuild.Rebuilder(gate)
    builder.request(settings(grid_points=30), 0.1)
    wait_for(lambda: gate.started == [30])
    builder.request(settings(grid_points=40), 0.2)
    again = builder.request(settings(grid_points=30, max_torque=0.01), 0.3)   # not a model key
    gate.release(30)
    assert builder.wait(60.0)
    built = builder.take()
    assert built.request is again and built.plant.grid_points == 30
    assert gate.started == [30]


def test_a_cancelled_build_hands_nothing_over():
    gate = Gate()
    builder = rebuild.Rebuilder(gate)
    builder.request(settings(grid_points=30), 0.1)
    builder.cancel()
    gate.release(30)
    assert builder.wait(60.0)
    assert builder.take() is None and builder.wanted is None and builder.discarded == 1


def test_a_failing_build_hands_over_its_reason_and_the_engine_keeps_its_model():
    gate = Gate(fail=2000)
    builder = rebuild.Rebuilder(gate)
    engine = Engine(sim_settings.build_plant(SETTINGS), Limits(0.0, 0.0))
    engine.command(VELOCITY, 0.2)
    builder.request(settings(grid_points=2000), engine.time)
    gate.release(2000)
    while builder.wanted is not None:      # the step loop: step, and look between steps
        assert engine.step()
        built = builder.take()
        if built is not None:
            assert built.plant is None and built.physics is None
            assert built.error == 'MemoryError: cannot allocate the stage factors'
    assert engine.plant.grid_points == 20 and engine.steps > 0
    # a failure the model itself raises keeps its own words
    builder = rebuild.Rebuilder()
    builder.request(settings(method='thesis', grid_points=21), 0.0)
    assert builder.wait(60.0)
    assert "Simpson's torque rule needs the published nodal grid with even N" in \
        builder.take().error


def report(engine, pacer, **rebuild_status):
    return {s.part: s for s in StatusReport().statuses(engine, pacer, Settings(
        1.0, 0.0, 100.0, DEFAULT_SCENE, '/sim/reset', **rebuild_status))}


def test_the_model_status_says_rebuilding_and_failed():
    engine = Engine(Plant(load_scene(DEFAULT_SCENE)), Limits(0.0, 0.0))
    pacer = Pacer()
    text = rebuild.describe(settings(grid_points=2000))
    model = report(engine, pacer, rebuilding=text, rebuilding_for=0.8)['model']
    assert model.level == OK and model.message == (
        f'valid; rebuilding: N = 2000, method hermite, time step 0.001 s, scene {DEFAULT_SCENE}, '
        'since 0.8 s')
    assert model.values['rebuilding'] == text
    slow = report(engine, pacer, rebuilding=text, rebuilding_for=rebuild.SLOW_BUILD + 1)
    assert slow['model'].level == WARN
    failed = report(engine, pacer, rebuild_failed=f'{text}: MemoryError')['model']
    assert failed.level == ERROR and 'the running model goes on' in failed.message
    assert failed.values['validity'] == 'valid'    # what a resimulation compares


def test_a_stall_across_a_swap_shows_in_the_pacing_figures():
    # The node's step loop: due, advance, settle at every tick; the swap does
    # not move the anchor, so a step loop that stood still for 2 s is reported.
    wall = Wall()
    pacer = Pacer(wall)
    engine = Engine(Plant(load_scene(DEFAULT_SCENE)), Limits(0.0, 0.0))
    dt = engine.plant.time_step

    def tick(seconds):
        wall.now += seconds
        due = pacer.due(engine.time, engine.plant.time_step, 1.0, 0.0)
        budget = int(BATCH_BUDGET / 2e-4)       # steps that fit a batch at 0.2 ms a step
        engine.advance(min(due, budget))
        return pacer.settle(engine.time, engine.plant.time_step, 1.0)

    for _ in range(100):
        assert tick(0.01) == 0.0
    pacer.window(engine.time)
    wall.now += 2.0                 # the step loop stood still ...
    engine.replace_plant(Plant(load_scene(DEFAULT_SCENE), 40, dt))    # ... then swapped
    dropped = tick(0.01)
    assert dropped == pytest.approx(2.0 - BATCH_BUDGET / 2e-4 * dt + 0.01, abs=2 * dt)
    statuses = report(engine, pacer)
    clock = statuses['clock']
    assert clock.level == WARN and 'behind real time' in clock.message, clock.message
    assert float(clock.values['dropped simulation time (s)']) == pytest.approx(dropped)
    assert float(clock.values['longest stall over the window (s)']) == pytest.approx(2.01)
    assert clock.values['overruns'] == 1 and clock.values['grid points'] == 40
