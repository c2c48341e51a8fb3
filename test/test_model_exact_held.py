"""
Exact held stretches: `held_scheme='exponential'` advances a held hub rate by the exact flow.

Between rate jumps the semi-discrete Hermite model is linear with constant
coefficients, so its matrix exponential advances a held stretch with no time
error; the jumps are split exactly inside a step as always.  On the N = 20
thesis pulse at 1 ms (edges off the step grid) the run then equals the same
grid's converged-in-time solution: the Gauss steps converge to it as the step
shrinks, and a run at another step, edges elsewhere, agrees with it to rounding.
"""
import math
from pathlib import Path

from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.hermite import EXPONENTIAL_MAX_ELEMENTS
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
import numpy as np
import pytest

THESIS = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'thesis.yaml')
BEAM = THESIS.beam.nondimensional()
MS = 1e-3 / THESIS.beam.time_scale
TE = cancelling_final_time(ModalBeam.build(BEAM, 8).frequency[0], math.pi / 2, 6)
PULSE = rectangular_pulse((math.pi / 2) / TE, TE)
END = 1.2 * TE


def _tip(scheme, dt, effects=Effects(), profile=PULSE, end=END, n=20):
    """Give the tip deflection at the multiples of 1 ms, by steps of dt (1 ms / an integer)."""
    model = HermiteModel.build(BEAM, n, dt, effects=effects, held_scheme=scheme)
    steps = int(round(end / dt))
    tip = np.asarray(drive_profile(model, profile, steps).tip)
    return tip[::int(round(MS / dt))]


def _difference(a, b):
    k = min(len(a), len(b))
    return np.abs(a[:k] - b[:k]).max() / np.abs(b[:k]).max()


def test_the_pulse_edges_fall_inside_steps():
    assert abs(TE / MS - round(TE / MS)) > 0.1


def test_the_exact_run_does_not_depend_on_the_step():
    exact = _tip('exponential', MS)
    assert _difference(_tip('exponential', MS / 4), exact) < 1e-9


def test_the_gauss_steps_converge_to_the_exact_run():
    exact = _tip('exponential', MS)
    errors = [_difference(_tip('gauss', MS / k), exact) for k in (1, 2, 4, 8)]
    # about first order on a pulse (every grid mode is excited): each halving halves it
    assert all(b < 0.6 * a for a, b in zip(errors, errors[1:])), errors
    assert errors[0] > 1e-4          # so that the exact run is a real gain at 1 ms


def test_every_effect_held_stretch_matches_fine_gauss_steps():
    every = Effects(rotary_inertia=False, centrifugal_stiffening=True, extension=True,
                    damping=1e-3, payload_mass=0.5, payload_inertia=1e-3)
    profile = rectangular_pulse(0.3 * (math.pi / 2) / TE, 0.3 * TE)
    end = 0.5 * TE
    exact = _tip('exponential', MS, every, profile, end, n=6)
    fine = _tip('gauss', MS / 16, every, profile, end, n=6)
    assert _difference(fine, exact) < 1e-3
    assert _difference(_tip('exponential', MS / 2, every, profile, end, n=6), exact) < 1e-9


def test_a_bad_scheme_or_grid_is_refused():
    with pytest.raises(ValueError, match='held_scheme must be one of gauss, exponential'):
        HermiteModel.build(BEAM, 8, MS, held_scheme='exact')
    with pytest.raises(ValueError, match=f'at most {EXPONENTIAL_MAX_ELEMENTS} elements'):
        HermiteModel.build(BEAM, EXPONENTIAL_MAX_ELEMENTS + 1, MS, held_scheme='exponential')
