"""The geometrically exact reference's convergence arithmetic, on synthetic runs."""
from flexbeam_sim.benchmarks import exact_reference
import numpy as np
import pytest

T = np.linspace(0.0, 8.0, 801)
TRUE = 0.04 * np.sin(7.5 * T) * (1 - np.exp(-T))
SHAPE = np.cos(3.0 * T)


def runs_of(name, scale=1.0, order=1.7, steps=(1e-3, 5e-4, 2.5e-4), fine=()):
    runs = {f'{name}|16|{d:.3e}': scale * (TRUE + 40.0 * d ** order * SHAPE) for d in steps}
    for d in fine:   # a finer grid: the same time error, a small space error less
        runs[f'{name}|32|{d:.3e}'] = scale * (TRUE + 40.0 * d ** order * SHAPE + 1e-6 * SHAPE)
    return runs


def test_the_ladder_is_extrapolated_at_the_order_it_shows():
    tip, space, time_gap, shift, label = exact_reference.reference(runs_of('smooth'), 'smooth')
    assert np.max(np.abs(tip - TRUE)) < 1e-9
    assert 'order 1.70' in label and shift > 0 and time_gap > 0
    assert np.isnan(space)


def test_a_finer_grid_takes_the_ladders_time_correction():
    runs = runs_of('smooth', fine=(5e-4,))
    tip, space, *_, label = exact_reference.reference(runs, 'smooth')
    assert np.max(np.abs(tip - (TRUE + 1e-6 * SHAPE))) < 1e-9
    assert space == pytest.approx(1e-6 / np.max(np.abs(runs['smooth|16|2.500e-04'])), rel=1e-3)
    assert label.startswith('32 elements at 0.5 ms')


def test_a_turn_run_at_one_step_borrows_the_time_correction_of_its_sibling():
    runs = {**runs_of('smooth'), **runs_of('smooth-30deg', scale=1 / 3, steps=(5e-4,))}
    got = exact_reference.reference(runs, 'smooth-30deg')
    tip, *_, label = exact_reference.borrowed(runs, 'smooth-30deg', got)
    assert np.max(np.abs(tip - TRUE / 3)) < 1e-9
    assert "smooth's correction" in label
