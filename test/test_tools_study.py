"""The accuracy-against-cost study, on its quick plan (a minute)."""
import csv
import math

from flexbeam_sim.tools import study


def test_study_writes_its_outputs_with_two_errors_and_two_costs_per_run(tmp_path):
    rows = study.run(tmp_path, 'quick', log=lambda msg: None, tables=False)
    for suffix in ('md', 'csv', 'png'):
        path = tmp_path / f'accuracy_cost.{suffix}'
        assert path.exists() and path.stat().st_size > 0
    with open(tmp_path / 'accuracy_cost.csv') as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows) == len(study.runs(study.PLANS['quick']))
    # every variant is a row family: a method or an effect added later is one more row
    assert {r['variant'] for r in table} == {v.label for v in study.VARIANTS}
    for row in table:
        for key in ('tip_max_rel', 'tip_rms_rel', 'exact_beam_max_rel', 'bare_real_time_factor'):
            assert math.isfinite(float(row[key])), (row, key)
        assert float(row['tip_rms_rel']) <= float(row['tip_max_rel'])
        if row['method'] != 'modal':
            assert float(row['node_real_time_factor']) > 0
    text = (tmp_path / 'accuracy_cost.md').read_text()
    assert 'load average' in text and 'target on the smooth pulse' in text
    assert 'goal' not in text.lower()
    by = {(r.variant, r.size): r for r in rows}
    # the Hermite elements converge against the linear solution ...
    assert by[('hermite', 10)].tip_max < by[('hermite', 5)].tip_max / 8
    # ... but not against the geometrically exact beam: the linear model is the floor there,
    # and simple flexure (no stiffening) leaves far more out than the stiffened beam
    stiff = by[('hermite+stiffening', 10)]
    assert stiff.exact_max > 3 * stiff.tip_max
    assert by[('hermite', 10)].exact_max > 5 * stiff.exact_max
    assert any(r.pareto for r in rows)


def test_a_repeated_run_keeps_the_best_times_and_must_give_the_same_errors():
    import math
    import pytest

    def row(bare, build, tip=1e-4):
        return study.Row('smooth', 'hermite', 'hermite', 'simple flexure', 20, 4.0, tip, 1e-5,
                         0.04, 0.01, bare, 2 * bare, build)
    best = study._fastest(row(2e-3, 3e-3), row(1e-3, 4e-3))
    assert (best.bare, best.bare_cpu, best.build) == (1e-3, 2e-3, 3e-3)
    assert math.isnan(study._fastest(row(2e-3, math.nan), row(1e-3, math.nan)).build)
    with pytest.raises(RuntimeError, match='not deterministic'):
        study._fastest(row(2e-3, 3e-3), row(1e-3, 3e-3, tip=2e-4))


def test_later_rounds_rerun_all_but_the_large_deflection_model_and_keep_the_best(monkeypatch):
    from types import SimpleNamespace

    class InTurn:

        def map(self, function, tasks, progress=None):  # noqa: A003 (the executors' name)
            return [function(task) for task in tasks]
    runs = []

    def task(t):
        runs.append(t[3].effects)
        return 10 - len(runs)       # each run faster than the last
    monkeypatch.setattr(study, '_task', task)
    tasks = [('bare', None, None, SimpleNamespace(effects=e), 0, 0.0, 0.0)
             for e in ('simple flexure', 'large deflection', 'stiffened')]
    got = study._best_of_rounds(InTurn(), tasks, 3, min, lambda msg: None, None)
    assert runs.count('large deflection') == 1 and len(runs) == 7
    assert got == [4, 8, 3]
