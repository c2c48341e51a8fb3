"""Beam parameters: the thesis's data, their nondimensional form, and refusals."""
import math

from flexbeam_sim.model.methods import compile_model
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.paths import default_beam_file
import pytest

THESIS_YAML = default_beam_file()


def test_thesis_beam_nondimensional_form_matches_spec():
    beam = load_beam(THESIS_YAML)
    nd = beam.nondimensional()
    assert nd.slenderness == pytest.approx(1.028864e-7, rel=2e-6)
    assert nd.hub_inertia == pytest.approx(0.091146, rel=1e-4)
    assert nd.hub_radius == pytest.approx(0.125, rel=1e-12)
    w1 = 1.8751041 ** 2 * math.sqrt(nd.slenderness)
    te = math.sqrt(4 * 36 * math.pi ** 2 + math.pi ** 2 / 4) / w1
    assert te == pytest.approx(33456.3, abs=0.1)
    assert te * beam.time_scale == pytest.approx(4.98, abs=0.005)
    assert w1 / beam.time_scale / (2 * math.pi) == pytest.approx(1.2057, abs=1e-4)


def _write(tmp_path, text):
    path = tmp_path / 'beam.yaml'
    path.write_text(text)
    return path


GOOD = THESIS_YAML.read_text()


@pytest.mark.parametrize('old,new,named', [
    ('length: 0.762', 'length: -0.762', 'beam.length'),
    ('youngs_modulus: 71.0e9', 'youngs_modulus: .nan', 'beam.youngs_modulus'),
    ('density: 2710.0', 'density: 0', 'beam.density'),
    ('inertia: 1.7628e-3', 'inertia: -1.0', 'hub.inertia'),
    ('area: 1.613e-5', 'area: lots', 'beam.area'),
    ('  radius: 0.09525', '  radius: 0.09525\n  colour: red', 'hub.colour'),
    ('  second_moment: 9.6361e-13', '', 'beam.second_moment'),
])
def test_bad_parameters_name_the_field_and_the_file(tmp_path, old, new, named):
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new))
    with pytest.raises(ParameterError) as err:
        load_beam(path)
    assert named in str(err.value)
    assert str(path) in str(err.value)


def test_missing_file_and_bad_yaml_are_named(tmp_path):
    with pytest.raises(ParameterError, match='nowhere.yaml'):
        load_beam(tmp_path / 'nowhere.yaml')
    with pytest.raises(ParameterError, match='not valid YAML'):
        load_beam(_write(tmp_path, 'beam: [unclosed'))


@pytest.mark.parametrize('method,grid_points', [('fd-staggered', 2), ('fd-staggered', 4),
                                                ('fd-staggered', 3.5), ('hermite', 0),
                                                ('hermite', 3.5)])
def test_grid_too_small_for_the_stencil_is_refused(method, grid_points):
    nd = load_beam(THESIS_YAML).nondimensional()
    with pytest.raises(ValueError, match='grid_points'):
        compile_model(nd, grid_points, 1.0, method)


@pytest.mark.parametrize('time_step', [0.0, -1.0, float('nan'), float('inf')])
def test_non_positive_time_step_is_refused(time_step):
    nd = load_beam(THESIS_YAML).nondimensional()
    with pytest.raises(ValueError, match='time_step'):
        compile_model(nd, 20, time_step)
