"""
Method hermite-exact through the engine as the node runs it: the thesis pulse with no time error.

The N = 20 thesis pulse, sent as a velocity-step trajectory whose edges fall
inside 1 ms steps.  The converged-in-time run of the same grid is the exact
held flow at another step (edges elsewhere in their steps), which
test_model_exact_held shows the Gauss steps converge to.
"""
import math

from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import TRAJECTORY
import numpy as np
from pulses import pulse
import pytest

SCENE = load_scene('scenes/thesis.yaml')
T = SCENE.beam.time_scale
TE = cancelling_final_time(ModalBeam.build(SCENE.beam.nondimensional(), 8).frequency[0],
                           math.pi / 2, 6) * T          # s
RATE = (math.pi / 2) / TE
END = 1.2 * TE
SAMPLES = int(END / 1e-3)


def _pulse():
    # as the trajectory node sends it: a pair of points at each edge (planning/edges.py)
    return pulse((0.0, TE), (RATE, 0.0))


def _engine_tip(method, per_ms):
    """Give the tip (m) at every 1 ms of the pulse through the engine, steps of 1 ms / per_ms."""
    engine = Engine(Plant(SCENE, 20, 1e-3 / per_ms, method), Limits(0.0, 0.0))
    engine.command(TRAJECTORY, _pulse())
    tip = [engine.plant.tip_deflection]
    for _ in range(SAMPLES):
        assert engine.advance(per_ms), engine.fault
        tip.append(engine.plant.tip_deflection)
    return np.array(tip)


def _converged_tip():
    """Give the same grid's run converged in time: the exact held flow at 1/4 ms."""
    dt = 1e-3 / 4 / T
    model = HermiteModel.build(SCENE.beam.nondimensional(), 20, dt, held_scheme='exponential')
    run = drive_profile(model, rectangular_pulse(RATE * T, TE / T), 4 * SAMPLES)
    return np.asarray(run.tip)[::4] * SCENE.beam.length


def _difference(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope='module')
def converged():
    return _converged_tip()


def test_the_edges_fall_inside_steps():
    assert abs(TE / 1e-3 - round(TE / 1e-3)) > 0.1
    assert abs(TE / (1e-3 / 4) - round(TE / (1e-3 / 4))) > 0.1


def test_hermite_exact_at_1_ms_is_the_converged_run(converged):
    assert _difference(_engine_tip('hermite-exact', 1), converged) < 1e-6


def test_the_gauss_error_falls_monotonically_as_the_step_shrinks(converged):
    errors = [_difference(_engine_tip('hermite', k), converged) for k in (1, 2, 4)]
    assert errors[0] > 1e-5         # the exact method is a real gain at 1 ms
    assert all(b < 0.7 * a for a, b in zip(errors, errors[1:])), errors


def test_the_node_settings_take_it_and_refuse_a_grid_above_its_limit():
    base = {'method': 'hermite-exact', 'frame_id': 'world', 'grid_points': 80}
    assert sim_settings.check(base) is None
    refusal = sim_settings.check({**base, 'grid_points': 81})
    assert "above 80, the finest grid of method 'hermite-exact'" in refusal
    assert 'dense flow of the whole grid' in refusal
