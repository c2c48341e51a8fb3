"""The accuracy-against-cost study, on a tiny sweep (a few seconds)."""
import csv
import math

from flexbeam_sim.tools import study

TINY = {'grids': (10, 20, 40), 'steps_per_te': (1250,),
        'modal_terms': {'rectangular': (2, 4), 'smooth': (2,)}}


def test_study_writes_its_outputs_and_errors_converge_with_the_grid(tmp_path):
    rows = study.run(tmp_path, TINY, 'test', log=lambda msg: None)
    for suffix in ('md', 'csv', 'png'):
        path = tmp_path / f'accuracy_cost.{suffix}'
        assert path.exists() and path.stat().st_size > 0
    with open(tmp_path / 'accuracy_cost.csv') as f:
        table = list(csv.DictReader(f))
    hermite_grids = len(study.GRIDS['hermite']['full'])
    assert len(table) == len(rows) == 2 * (3 * 3 + hermite_grids) + 2 + 1
    for row in table:
        for key in ('tip_max_rel', 'tip_rms_rel', 'residual1_error_rel', 'torque_rms_rel',
                    'real_time_factor'):
            assert math.isfinite(float(row[key])), (row, key)
        assert float(row['tip_rms_rel']) <= float(row['tip_max_rel'])
        assert float(row['real_time_factor']) > 0
    for maneuver in ('rectangular', 'smooth'):
        fd = sorted((r for r in rows if r.maneuver == maneuver and r.method == 'fd-staggered'),
                    key=lambda r: r.grid_points)
        errors = [r.tip_rms for r in fd]
        assert all(b < 0.7 * a for a, b in zip(errors, errors[1:])), errors
        freq = [abs(r.freq_space) for r in fd]
        assert all(b < a for a, b in zip(freq, freq[1:])), freq
        assert any(r.pareto for r in rows if r.maneuver == maneuver)
    # the Hermite elements converge faster than second order on the smooth pulse
    hermite = sorted((r for r in rows if r.maneuver == 'smooth' and r.method == 'hermite'),
                     key=lambda r: r.grid_points)
    errors = [r.tip_rms for r in hermite]
    assert errors[1] < errors[0] / 8, errors
    modal = [r.tip_rms for r in rows if r.maneuver == 'rectangular' and r.method == 'modal']
    assert modal[1] < modal[0]
