"""
A run-time model swap carries the beam's state over; its energy stays continuous (issue 28, 4).

Through the ROS-free swap the node makes (sim/rebuild.py's build, then
Engine.replace_plant), for every method, grid and time-step changes both
ways.  The bounds are docs/robustness.md's: a time-step change keeps the
beam's energy (to round-off, or within the thesis scheme's O((w dt)^2)),
a grid change within the two grids' own difference, which shrinks with
the coarser cell dx (first order for the published clamp of thesis and
fd-staggered, far less for fd-ghost and hermite).
"""
from flexbeam_sim.model.methods import MAX_GRID_POINTS
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import VELOCITY
import pytest

BASE = {'scene': DEFAULT_SCENE, 'accuracy_target': 0.0, 'max_velocity': 0.0, 'max_torque': 0.0}
# relative beam energy change a grid change may make, per unit of the coarser cell dx
GRID_BOUND = {'thesis': 3.0, 'fd-staggered': 3.0, 'fd-ghost': 0.25, 'hermite': 0.25,
              'hermite-exact': 0.25}
# and a time-step change, least and most (else round-off): the thesis scheme (beta = 1/2)
# counts the rate in the mass M + dt^2 K / 4, so it never gains, and a mode gives up a
# share of its energy of order (w dt)^2 (the modes the step cannot resolve, most of theirs)
STEP_BOUND = {'thesis': (-0.05, 1e-8), 'fd-staggered': (-1e-8, 1e-8),
              'fd-ghost': (-1e-8, 1e-8), 'hermite': (-1e-8, 1e-8),
              'hermite-exact': (-1e-8, 1e-8)}


def _grids(method, *grids):
    """Give the grids a test swaps between, halved until the method takes them all."""
    while max(grids) > MAX_GRID_POINTS[method][0]:
        grids = tuple(n // 2 for n in grids)
    return grids


def _settings(method, grid_points, time_step):
    return {**BASE, 'method': method, 'grid_points': grid_points, 'time_step': time_step}


def _engine(method, grid_points, time_step, until):
    """Give the thesis arm after `until` s of the issue's 0.02 rad/s command : the beam rings."""
    engine = Engine(rebuild.build(_settings(method, grid_points, time_step))[0], Limits(0, 0))
    engine.command(VELOCITY, 0.02)
    while engine.time < until - 1e-12:
        assert engine.step(), engine.fault
    return engine


def _beam_energy(plant):
    """Give the energy less the rigid arm's: what the beam holds (its share is small)."""
    return plant.energy - 0.5 * plant.scene.rigid_inertia * plant.hub_rate ** 2


def _swap(engine, method, grid_points, time_step):
    before = _beam_energy(engine.plant)
    engine.replace_plant(*rebuild.build(_settings(method, grid_points, time_step)))
    return (_beam_energy(engine.plant) - before) / before


@pytest.mark.parametrize('method', list(METHODS))
def test_a_grid_change_keeps_the_beam_energy_within_the_grids_difference(method):
    jumps = {}
    small, large = _grids(method, 20, 40), _grids(method, 80, 160)
    pairs = tuple(zip(small, large))
    for coarse, fine in pairs:
        for a, b in ((coarse, fine), (fine, coarse)):
            engine = _engine(method, a, 1e-4, 0.3)
            jumps[a, b] = _swap(engine, method, b, 1e-4)
            assert abs(jumps[a, b]) <= GRID_BOUND[method] / coarse, (a, b, jumps[a, b])
    # the grids' difference, and with it the jump, shrinks as both grids refine (hermite
    # to a finer grid is exact: its cubics are the finer grid's too, to round-off)
    (c1, f1), (c2, f2) = pairs
    for finer, coarser in (((c2, f2), (c1, f1)), ((f2, c2), (f1, c1))):
        assert abs(jumps[finer]) < max(abs(jumps[coarser]), 1e-8)


@pytest.mark.parametrize('method', list(METHODS))
@pytest.mark.parametrize('steps', [(1e-4, 2e-3), (2e-3, 1e-4), (1e-5, 2e-3)])
def test_a_time_step_change_keeps_the_beam_energy(method, steps):
    old, new = steps
    engine = _engine(method, 20, old, 0.3)
    least, most = STEP_BOUND[method]
    assert least <= _swap(engine, method, 20, new) <= most


@pytest.mark.parametrize('method', list(METHODS))
def test_the_issues_swaps_leave_the_arms_energy_where_it_was(method):
    # issue 28 item 4: N = 40 at 1 us, then N = 400, then 2 ms, then 0.1 ms; it went
    # 1.8e-5 J -> 5.4 J -> 5.9e6 J and faulted (the hub still spinning up: the energy
    # is mostly the hub's, and the beam's share may be negative, so the whole arm's)
    start, fine = _grids(method, 40, 400)
    engine = _engine(method, start, 1e-6, 0.02)
    grid = GRID_BOUND[method] / start
    for grid_points, time_step, (least, most) in ((fine, 1e-6, (-grid, grid)),
                                                  (fine, 2e-3, STEP_BOUND[method]),
                                                  (fine, 1e-4, STEP_BOUND[method])):
        before = engine.plant.energy
        engine.replace_plant(*rebuild.build(_settings(method, grid_points, time_step)))
        jump = engine.plant.energy / before - 1.0
        assert least <= jump <= most, (grid_points, time_step, jump)
        for _ in range(2000 if time_step == 1e-6 else 5):    # the fine grid rings at 1 us
            assert engine.step(), engine.fault
    # and it runs on, the beam holding less than the rigid arm's energy at the command
    for _ in range(500):
        assert engine.step(), engine.fault
    assert engine.plant.energy < engine.plant.scene.rigid_inertia * 0.02 ** 2
