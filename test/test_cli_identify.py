"""
`ros2 run flexbeam_sim identify` on a recording made here, and its refusal of a cut one.

The recording is of a changed noisy_sensors arm (test/identify_recordings.py);
the fit runs in the colcon-built workspace as a user runs it, and the
fitted scene it writes is loaded and compared with the true arm.
"""
from dataclasses import replace

from cli_support import require_ros2
from cli_support import run
from flexbeam_sim.bag.simulated import record
from flexbeam_sim.bag.simulated import smooth_move
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.sensors import Noise
import pytest

NOISY = 'scenes/noisy_sensors.yaml'


def _true_arm():
    start = load_scene(NOISY)
    beam = replace(start.beam, youngs_modulus=start.beam.youngs_modulus * 1.15,
                   density=start.beam.density * 0.9)
    sensors = replace(start.sensors, tip_deflection=Noise(1e-4, 7e-5))
    return replace(start, beam=beam, sensors=sensors, seed=23)


@pytest.mark.slow
def test_identify_writes_a_fitted_scene_report_and_figure(tmp_path, domain):
    require_ros2()
    truth = _true_arm()
    path = record(tmp_path / 'run.mcap', truth, [('trajectory', 0.1, smooth_move(0.05, 0.8))],
                  3.5)
    check = record(tmp_path / 'check.mcap', truth,
                   [('trajectory', 0.1, smooth_move(-0.04, 0.6))], 3.0)
    out = tmp_path / 'fitted.yaml'
    result = run(['ros2', 'run', 'flexbeam_sim', 'identify', str(path), '--scene', NOISY,
                  '--out', str(out), '--validate', str(check)], domain,
                 timeout=600)
    assert result.returncode == 0, result.stdout
    assert 'youngs_modulus' in result.stdout and 'wrote' in result.stdout, result.stdout
    assert 'simulations, cost' in result.stdout      # the progress
    fitted = load_scene(out)
    assert fitted.beam.youngs_modulus == pytest.approx(truth.beam.youngs_modulus, rel=2e-3)
    assert fitted.beam.density == pytest.approx(truth.beam.density, rel=2e-3)
    report = out.with_suffix('.md').read_text()
    assert '99 % interval' in report and 'Validation on recordings not used' in report
    # the figure needs matplotlib, which a bare ROS install may lack: then it says so
    figure = out.with_suffix('.png')
    assert (figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' if figure.exists()
            else 'no figure: No module named' in result.stdout), result.stdout


def test_identify_refuses_a_cut_recording_with_the_reason(tmp_path, domain):
    require_ros2()
    path = record(tmp_path / 'short.mcap', _true_arm(),
                  [('trajectory', 0.1, smooth_move(0.05, 0.8))], 1.5)
    out = tmp_path / 'fitted.yaml'
    result = run(['ros2', 'run', 'flexbeam_sim', 'identify', str(path), '--scene', NOISY,
                  '--out', str(out), '--quiet'], domain, timeout=300)
    assert result.returncode == 1, result.stdout
    assert 'after the maneuver' in result.stdout and 'cut short' in result.stdout
    assert not out.exists()
