"""
What the linear beam leaves out: the table of its own error against a geometrically exact beam.

config/model_form.csv is written by the study (tools/study.py) from converged
Exudyn ANCF runs (docs/study/exact_reference.md); these tests hold the
reading of it, not its figures.
"""
import math
import time

from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import config_dir
from flexbeam_sim.planning import model_form
from flexbeam_sim.planning import step_cost
import pytest

ROWS = ((0.02, 0.001), (0.05, 0.004), (0.09, 0.009))


def test_the_error_goes_through_the_measured_rows_and_to_zero_with_the_amplitude():
    for amplitude, gap in ROWS:
        assert model_form.linear_model_error(amplitude, ROWS) == pytest.approx(gap)
    assert model_form.linear_model_error(0.0, ROWS) == 0.0
    assert model_form.linear_model_error(0.01, ROWS) == pytest.approx(0.0005)
    assert model_form.linear_model_error(0.035, ROWS) == pytest.approx(0.0025)
    # beyond the largest amplitude measured, in proportion to it
    assert model_form.linear_model_error(0.18, ROWS) == pytest.approx(0.018)


def test_the_deflection_past_which_the_error_exceeds_a_target_inverts_it():
    for target in (0.0002, 0.001, 0.003, 0.008, 0.02):
        limit = model_form.deflection_for(target, ROWS)
        assert model_form.linear_model_error(limit, ROWS) == pytest.approx(target)


def test_the_shipped_table_grows_with_the_amplitude_and_covers_the_validity_limit():
    rows = model_form.table()
    assert len(rows) >= 2
    amplitudes = [a for a, _ in rows]
    assert amplitudes == sorted(amplitudes)
    assert all(0.0 < gap < 0.05 for _, gap in rows)
    assert max(amplitudes) > 0.8 * VALIDITY_LIMIT
    assert rows[-1][1] > rows[0][1]


def test_a_missing_table_is_a_clear_error(tmp_path):
    with pytest.raises(model_form.ModelFormError, match='tools.study'):
        model_form.table(tmp_path / 'none.csv')


def test_the_cost_table_is_the_operation_counts_and_reads_no_clock(monkeypatch):
    # the shipped table is what the counts give now, with every clock made to fail
    def no_clock(*_):
        raise AssertionError('the cost table read a clock')
    for name in ('time', 'perf_counter', 'monotonic', 'process_time', 'thread_time'):
        monkeypatch.setattr(time, name, no_clock)
    from flexbeam_sim.planning import accuracy
    scene = load_scene('scenes/thesis.yaml')
    counted = step_cost.rows(scene, accuracy.GRIDS[:4], accuracy.TIME_STEPS)
    monkeypatch.undo()
    shipped = step_cost.read(config_dir() / step_cost.TABLE)
    for row in counted:
        key = (row['method'], row['grid_points'], float(row['time_step_ms']), row['drive'])
        assert shipped[key] == pytest.approx(float(row['us_per_step']) * 1e-6, rel=1e-9), key
    # a held period is one product: a torque drive (no products) costs more per step
    for (method, n, dt, drive), cost in shipped.items():
        if drive == 'torque' and (method, n, dt, 'velocity') in shipped:
            assert cost >= shipped[(method, n, dt, 'velocity')]
    assert math.isfinite(sum(shipped.values()))
