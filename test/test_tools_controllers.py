"""
tools/controllers.py, LQR against PD and ZVD: its figures and its beams are what it says.

The runs themselves are the tool's (docs/controllers.md); here the parts
a wrong table would come from.
"""
import math

from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning.lqr import reduced_model
from flexbeam_sim.tools import controllers
import numpy as np
import pytest


def test_the_figures_of_a_known_history():
    """A tip decaying as 5 mm e^-t: settles to 1 mm at ln 5 s, 5 e^-5.81 mm after the maneuver."""
    t = np.arange(1, 10001) * 1e-3
    history = {'t': t, 'tip': 5e-3 * np.exp(-t),
               'angle': np.full_like(t, controllers.ANGLE + 2e-3),
               'torque': np.where(t < 1.0, -0.012, 0.001)}
    f = controllers.figures(history, 5.81)
    assert f['settle_s'] == pytest.approx(math.log(5.0), abs=1e-3)
    assert f['residual_mm'] == pytest.approx(5.0 * math.exp(-5.81), rel=1e-3)
    assert f['peak_torque_mNm'] == pytest.approx(12.0)
    assert f['angle_error_mrad'] == pytest.approx(2.0)
    assert f['peak_tip_mm'] == pytest.approx(5.0, rel=1e-3)


def test_a_tip_still_above_a_millimetre_at_the_end_never_settles():
    t = np.arange(1, 1001) * 1e-2
    history = {'t': t, 'tip': 2e-3 * np.cos(t), 'angle': t, 'torque': t}
    assert math.isinf(controllers.figures(history, 5.81)['settle_s'])


@pytest.mark.parametrize('scene', controllers.SCENES)
@pytest.mark.parametrize('error', [0.1, -0.1])
def test_the_beams_with_an_error_have_every_frequency_that_much_off(scene, error, tmp_path):
    nominal = reduced_model(load_scene(f'scenes/{scene}.yaml'), 1e-3, 3).frequencies
    path = controllers.scene_with_error(scene, error, tmp_path)
    changed = reduced_model(load_scene(path), 1e-3, 3).frequencies
    assert changed == pytest.approx((1.0 + error) * nominal, rel=1e-9)
