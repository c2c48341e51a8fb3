"""The fitted scene is written as a scene file that load_scene reads back to the same scene."""
from dataclasses import replace

from flexbeam_sim.identify.scene_file import scene_text
from flexbeam_sim.model.scene import load_scene
import pytest


@pytest.mark.parametrize('name', ['scenes/noisy_sensors.yaml', 'scenes/lab_motor.yaml',
                                  'scenes/payload.yaml', 'scenes/damped.yaml',
                                  'scenes/quanser_rotflex.yaml'])
def test_a_scene_written_reads_back_equal(tmp_path, name):
    scene = load_scene(name)
    changed = replace(scene, beam=replace(scene.beam, youngs_modulus=scene.beam.youngs_modulus
                                          * 1.234567891))
    path = tmp_path / 'fitted.yaml'
    path.write_text(scene_text(changed, ['fitted by a test', '', 'second line']))
    again = load_scene(path)
    assert replace(again, source=changed.source) == changed
    assert path.read_text().startswith('# fitted by a test\n#\n# second line\n')
