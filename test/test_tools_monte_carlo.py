"""
The sensitivity study's Monte Carlo through a batch of arms equals its arms run one by one.

tools/sensitivity.run_task steps every shape on every drawn beam as one
batch (model/batch.py, a group per beam); run_alone steps each as its own
plant.Plant.  The batch writes the stage solve differently, so the two
agree to round-off: TOLERANCE of the largest residual.
"""
import math

from flexbeam_sim.tools import sensitivity
import numpy as np
import pytest

TOLERANCE = 1e-7


@pytest.fixture(scope='module')
def task():
    """Two shapes on three drawn beams, the commands cut to 2.5 s so that the arms ring."""
    tasks, plans, _ = sensitivity.monte_carlo_tasks(3)
    keep = [list(plans).index(s) for s in ('rectangular', 'zv')]
    rates = tuple(tasks[0].rates[i][:2500] for i in keep)
    return sensitivity.Task(('rectangular', 'zv'), rates, tasks[0].draws, tasks[0].beam)


def test_the_batch_equals_the_runs_one_by_one(task):
    runs, wall, cpu = sensitivity.run_task(task)
    alone = sensitivity.run_alone(task)
    assert len(runs) == len(alone) == 6 and wall > 0.0 and cpu >= 0.0
    batch, single = np.array(runs), np.array(alone)
    assert np.all(np.isfinite(single)) and np.min(single[:, 0]) > 1e-4   # they ring
    scale = np.max(np.abs(single[:, 0]))
    assert np.max(np.abs(batch[:, 0] - single[:, 0])) < TOLERANCE * scale
    assert np.array_equal(batch[:, 1], single[:, 1])
    # each beam its own: the drawn frequencies differ, and so do the residuals
    assert len(set(single[::2, 1])) == 3 and len(set(single[::2, 0])) == 3


def test_step_rates_keep_the_commanded_angle_at_every_step_end():
    times, rates = (0.0, 0.0105, 0.0302), (1.0, -0.5, 0.0)
    steps = sensitivity.step_rates(times, rates, 40)
    angle = np.concatenate([[0.0], np.cumsum(steps) * sensitivity.TIME_STEP])
    expected = [min(t, 0.0105) - 0.5 * max(0.0, min(t, 0.0302) - 0.0105)
                for t in np.arange(41) * sensitivity.TIME_STEP]
    assert np.allclose(angle, expected, rtol=0.0, atol=1e-15)
    assert steps[10] == pytest.approx(0.5 * 1.0 + 0.5 * -0.5) and steps[-1] == 0.0


def test_a_run_past_the_validity_limit_counts_as_the_worst():
    assert sensitivity._percentile(np.array([1.0, 2.0, math.nan]), 50) == 2.0
    assert sensitivity._percentile(np.array([1.0, 2.0, math.nan]), 95) == math.inf
    assert sensitivity._percentile(np.array([1.0, math.nan, math.nan]), 75) == math.inf
    finite = np.random.default_rng(1).normal(size=17)
    for q in (50, 95):
        assert sensitivity._percentile(finite, q) == pytest.approx(np.percentile(finite, q))
