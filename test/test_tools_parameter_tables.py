"""The documented parameter tables are the ones the nodes declare."""
from flexbeam_sim.tools import parameter_tables


def test_the_readme_and_docs_tables_match_the_declared_parameters():
    stale = parameter_tables.main(['--check'])
    assert stale == 0, 'run python -m flexbeam_sim.tools.parameter_tables'


def test_a_changed_declaration_makes_the_check_fail(tmp_path, monkeypatch):
    readme = tmp_path / 'README.md'
    readme.write_text('<!-- parameters:sim -->\n| stale |\n<!-- /parameters:sim -->\n')
    (tmp_path / 'docs').mkdir()
    (tmp_path / 'docs' / 'nodes.md').write_text('no tables\n')
    monkeypatch.setattr(parameter_tables, 'REPO', tmp_path)
    assert parameter_tables.main(['--check']) == 1
    assert parameter_tables.main([]) == 0
    assert '`grid_points`' in readme.read_text()
