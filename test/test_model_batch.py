"""
A batch of arms (model/batch.py) against the same arms stepped one by one by plant.Plant.

The batch writes the stage solve by one eigendecomposition instead of a
banded factorization per rate, so the two agree to round-off only:
TOLERANCE, relative to the largest |value| over the arms.  A wrong term
(a missing jump, the spin left out) is off by far more, as the last test
shows.
"""
from flexbeam_sim.model.batch import ArmBatch
from flexbeam_sim.model.batch import BatchError
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np
import pytest

TOLERANCE = 1e-8
DT = 1e-3
ARMS = 4
STEPS = 600
OUTPUTS = ('hub_angle', 'hub_rate', 'hub_torque', 'tip_deflection')
# scale of the random commands per drive: velocity rad/s, torque N m
DRIVES = {'velocity': 0.15, 'torque': 0.01}


def commands(drive: str, steps: int = STEPS, arms: int = ARMS, seed: int = 3):
    """Give smooth-ish random commands, one row per step, a column per arm."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(size=(steps, arms)), axis=0) / np.sqrt(steps)
    return DRIVES[drive] * walk


def run_both(scene: str, drive: str, grid_points: int = 12, rows=None):
    """Step a batch and ARMS plants with the same commands; give both outputs per step."""
    scene = load_scene(f'scenes/{scene}.yaml')
    batch = ArmBatch(Plant(scene, grid_points, DT), ARMS)
    plants = [Plant(scene, grid_points, DT) for _ in range(ARMS)]
    batch_out, single_out = [], []
    for row in commands(drive) if rows is None else rows:
        getattr(batch, f'step_{drive}')(row)
        for plant, value in zip(plants, row):
            getattr(plant, f'step_{drive}')(float(value))
        batch_out.append([getattr(batch, name) for name in OUTPUTS])
        single_out.append([[getattr(p, name) for p in plants] for name in OUTPUTS])
    assert not batch.fault.any() and all(p.validity() is None for p in plants)
    return np.array(batch_out), np.array(single_out)


def largest_error(batch, single) -> np.ndarray:
    """Give, per output, the largest difference over steps and arms relative to its peak."""
    scale = np.max(np.abs(single), axis=(0, 2))
    return np.max(np.abs(batch - single), axis=(0, 2)) / scale


@pytest.mark.parametrize('drive', sorted(DRIVES))
@pytest.mark.parametrize('scene', ['thesis', 'damped', 'payload', 'rayleigh', 'fast_spin'])
def test_a_batch_equals_the_arms_stepped_one_by_one(scene, drive):
    batch, single = run_both(scene, drive)
    assert np.max(np.abs(single[:, 3])) > 1e-4      # the beams really vibrate
    errors = largest_error(batch, single)
    assert np.all(errors < TOLERANCE), dict(zip(OUTPUTS, errors))


def test_held_rates_equal_the_arms_stepped_one_by_one():
    """A command held for many steps (the batch keeps its modal scale) and then changed."""
    rows = np.repeat(commands('velocity', 12), 50, axis=0)
    batch, single = run_both('thesis', 'velocity', rows=rows)
    errors = largest_error(batch, single)
    assert np.all(errors < TOLERANCE), dict(zip(OUTPUTS, errors))


def test_arms_with_different_commands_differ_and_equal_commands_agree():
    scene = load_scene('scenes/thesis.yaml')
    batch = ArmBatch(Plant(scene, 12, DT), 3)
    for j in range(200):
        batch.step_torque([0.01, 0.01, -0.01])
    tip = batch.tip_deflection
    assert tip[0] == tip[1] and abs(tip[0] - tip[2]) > 1e-4


def test_an_arm_past_the_validity_limit_stops_alone():
    scene = load_scene('scenes/thesis.yaml')
    plant = Plant(scene, 12, DT)
    batch = ArmBatch(plant, 2)
    steps = 0
    while not batch.fault[0] and steps < 5000:
        batch.step_velocity([40.0, 0.1])
        steps += 1
    assert batch.fault.tolist() == [True, False]
    frozen = batch.hub_angle[0], batch.tip_deflection[0]
    batch.step_velocity([40.0, 0.1])
    assert (batch.hub_angle[0], batch.tip_deflection[0]) == frozen
    assert batch.hub_angle[1] > 0.0


def test_a_wrong_term_is_caught():
    """The comparison sees a batch whose rate jump forgets the beam's momentum."""
    scene = load_scene('scenes/thesis.yaml')
    batch = ArmBatch(Plant(scene, 12, DT), ARMS)
    batch._c['jump'] = 0.0 * batch._c['jump']
    plants = [Plant(scene, 12, DT) for _ in range(ARMS)]
    for row in commands('velocity', 200):
        batch.step_velocity(row)
        for plant, value in zip(plants, row):
            plant.step_velocity(float(value))
    single = np.array([p.tip_deflection for p in plants])
    assert np.max(np.abs(batch.tip_deflection - single)) / np.max(np.abs(single)) > 1e-3


@pytest.mark.parametrize('scene, reason', [
    ('coupled', 'extension'), ('lab_motor', 'hub friction'), ('rigid', 'hermite beam')])
def test_a_scene_the_batch_cannot_step_is_refused_with_the_reason(scene, reason):
    with pytest.raises(BatchError, match=reason):
        ArmBatch(Plant(load_scene(f'scenes/{scene}.yaml'), 12, DT), 2)


@pytest.mark.parametrize('arms', [0, 2.5, True])
def test_a_bad_arm_count_is_refused(arms):
    with pytest.raises(BatchError, match='arms'):
        ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), arms)


def test_a_non_finite_command_is_refused_and_changes_nothing():
    batch = ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), 2)
    batch.step_velocity(0.3)
    before = batch.y.copy(), batch.steps
    with pytest.raises(BatchError, match='finite'):
        batch.step_torque([0.01, float('nan')])
    assert np.array_equal(batch.y, before[0]) and batch.steps == before[1]


def test_resetting_some_arms_leaves_the_others_as_they_were():
    batch = ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), 3)
    for _ in range(100):
        batch.step_velocity([0.1, 0.2, 0.3])
    kept = batch.beam_state[1], batch.hub_angle[1]
    batch.reset(np.array([True, False, True]))
    assert np.all(batch.beam_state[[0, 2]] == 0.0) and np.all(batch.hub_angle[[0, 2]] == 0.0)
    assert np.array_equal(batch.beam_state[1], kept[0]) and batch.hub_angle[1] == kept[1]


def test_groups_of_different_plants_equal_their_arms_stepped_one_by_one():
    """Each group its own beam (scenes of the same grid): the Monte Carlo's case."""
    names = ('thesis', 'payload', 'damped')
    plants = [Plant(load_scene(f'scenes/{name}.yaml'), 12, DT) for name in names]
    batch = ArmBatch.grouped(plants, 2)
    alone = [Plant(load_scene(f'scenes/{name}.yaml'), 12, DT) for name in names for _ in (0, 1)]
    for drive in sorted(DRIVES):
        batch.reset()
        for plant in alone:
            plant.reset()
        batch_out, single_out = [], []
        for row in commands(drive, arms=6):
            getattr(batch, f'step_{drive}')(row)
            for plant, value in zip(alone, row):
                getattr(plant, f'step_{drive}')(float(value))
            batch_out.append([getattr(batch, name) for name in OUTPUTS])
            single_out.append([[getattr(p, name) for p in alone] for name in OUTPUTS])
        batch_out, single_out = np.array(batch_out), np.array(single_out)
        errors = largest_error(batch_out, single_out)
        assert np.all(errors < TOLERANCE), (drive, dict(zip(OUTPUTS, errors)))
    # the groups really differ: one command moves each beam its own way
    batch.reset()
    for _ in range(200):
        batch.step_torque(0.01)
    tip = batch.tip_deflection
    assert tip[0] == tip[1] and tip[2] == tip[3] and len(set(tip[::2])) == 3


def test_plants_of_another_grid_or_step_are_refused_in_one_batch():
    scene = load_scene('scenes/thesis.yaml')
    with pytest.raises(BatchError, match='same unknowns'):
        ArmBatch.grouped([Plant(scene, 12, DT), Plant(scene, 10, DT)])
    with pytest.raises(BatchError, match='same time step'):
        ArmBatch.grouped([Plant(scene, 12, DT), Plant(scene, 12, 2 * DT)])
    with pytest.raises(BatchError, match='at least one plant'):
        ArmBatch.grouped([])


def test_a_plant_of_another_scheme_is_refused_not_stepped_by_gauss():
    """hermite-exact's held steps are the exact flow, which a batch does not step."""
    plant = Plant(load_scene('scenes/thesis.yaml'), 6, DT, 'hermite-exact')
    with pytest.raises(BatchError, match='Gauss scheme only'):
        ArmBatch(plant, 2)


# the arms split among threads: each arm's arithmetic is the same, only the
# products' blocking may differ (a part of one arm is a matrix-vector product):
# tighter than the batch against a Plant
THREAD_TOLERANCE = 1e-9


def thread_runs(drive: str, threads, grouped: bool):
    """Step one batch per thread count with the same commands; give their outputs per step."""
    names = ('thesis', 'payload', 'damped')
    if grouped:
        batches = [ArmBatch.grouped([Plant(load_scene(f'scenes/{s}.yaml'), 12, DT)
                                     for s in names], 2, threads=t) for t in threads]
    else:
        batches = [ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), 5, threads=t)
                   for t in threads]
    out = []
    for row in commands(drive, arms=batches[0].arms):
        for batch in batches:
            getattr(batch, f'step_{drive}')(row)
        out.append([[getattr(b, name) for name in OUTPUTS] for b in batches])
    return np.array(out)           # (steps, threads, outputs, arms)


@pytest.mark.parametrize('drive', sorted(DRIVES))
@pytest.mark.parametrize('grouped', [False, True], ids=['arms split', 'groups split'])
def test_the_results_do_not_depend_on_the_thread_count(drive, grouped):
    """One thread against 2 and 3 (5 arms: uneven parts) and more threads than arms."""
    out = thread_runs(drive, (1, 2, 3, 8), grouped)
    assert np.max(np.abs(out[:, 0, 3])) > 1e-4          # the beams really vibrate
    scale = np.max(np.abs(out[:, 0]), axis=(0, 2))
    for k in range(1, out.shape[1]):
        errors = np.max(np.abs(out[:, k] - out[:, 0]), axis=(0, 2)) / scale
        assert np.all(errors < THREAD_TOLERANCE), dict(zip(OUTPUTS, errors))


def test_a_threaded_step_holds_openblas_at_one_thread_and_puts_it_back():
    from flexbeam_sim.model import blas_threads
    libraries = blas_threads._lookup()
    if not libraries:
        pytest.skip('numpy is not linked against OpenBLAS here')
    path, get, put = libraries[0]
    assert 'numpy' in path                              # the library of numpy's products
    before = get()
    put(3)
    try:
        batch = ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), 4, threads=2)
        seen = []
        stepped = batch._velocity_part

        def spy(part, *args):
            seen.append(blas_threads.threads())
            stepped(part, *args)

        batch._velocity_part = spy
        batch.step_velocity(0.1)
        assert seen == [1, 1] and blas_threads.threads() == 3
    finally:
        put(before)


@pytest.mark.parametrize('threads', [0, 1.5, False])
def test_a_bad_thread_count_is_refused(threads):
    with pytest.raises(BatchError, match='threads'):
        ArmBatch(Plant(load_scene('scenes/thesis.yaml'), 12, DT), 2, threads=threads)


def test_a_torque_read_late_is_the_torque_read_at_every_step():
    """
    A velocity step's torque is worked out when read: the same numbers.

    Read after velocity and torque steps, across a reset of some arms and an
    arm that passes the validity limit, against a batch read at every step.
    """
    scene = load_scene('scenes/thesis.yaml')
    every, late = (ArmBatch(Plant(scene, 12, DT), 3) for _ in range(2))
    rows = commands('velocity', 300, arms=3)
    rows[150:, 0] = 40.0                                  # arm 0 runs past the limit
    reads = 0
    for k, row in enumerate(rows):
        for batch in (every, late):
            if 100 <= k < 130:
                batch.step_torque(0.1 * row)
            else:
                batch.step_velocity(row)
            if k == 140:
                batch.reset([1])
        torque = every.hub_torque
        if k % 37 == 0 or k in (99, 129, 140, 141) or k == len(rows) - 1:
            assert np.array_equal(late.hub_torque, torque), k
            reads += 1
    assert every.fault.tolist() == [True, False, False] and reads > 10
    assert np.array_equal(late.beam_state, every.beam_state)
