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
from oracles import undamped_flow
import pytest
import scipy.linalg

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


@pytest.mark.parametrize('spin, tolerance', [(0.0, 1e-9), (0.3, 1e-9), (2.0, 1e-7)])
def test_a_held_stretch_is_the_undamped_rows_solved_to_40_digits(spin, tolerance):
    # 1000 held steps of the N = 20 flow against the same rows' modal solution in
    # mpmath; `spin` in first clamped frequencies (2: a mode softened below zero, cosh).
    # The scaled-and-squared exponential it replaced was 3e-9 off at rest.
    model = HermiteModel.build(BEAM, 20, 5 * MS, held_scheme='exponential')
    n, steps = model.n_bending, 1000
    rate = spin * model.natural_frequencies(1)[0]
    mass = model.mass.to_dense()
    stiffness = model.stiffness.to_dense() + rate * rate * model.spin.to_dense()
    bend = np.linalg.solve(mass, model.coupling)      # the shape a hub rate jump leaves
    start = np.concatenate([np.zeros(n), -rate * bend]) if rate else \
        np.concatenate([bend, np.zeros(n)])
    exact = undamped_flow(mass, stiffness, start, steps * model.time_step)
    flow = model.transition(rate).matrix
    y = start
    for _ in range(steps):
        y = flow @ y
    assert np.abs(y - exact).max() < tolerance * np.abs(exact).max()


def _counted(monkeypatch, module, name):
    calls = []
    original = getattr(module, name)

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, counting)
    return calls


@pytest.mark.parametrize('damping', [0.0, 1e-3])
def test_a_run_takes_one_flow_per_held_rate_and_piece_length(monkeypatch, damping):
    # The smooth pulse at 5 ms: two held rates, and a held piece in each step split
    # at a ramp's end.  A damped model takes one exponential for each, the held map
    # reusing the step's; an undamped one solves modes once per rate instead (a
    # piece's rate differs from its stretch's only below the rows' rounding).
    from flexbeam_sim.model.gauss_legendre import SmoothPiece
    from flexbeam_sim.model.maneuvers import SmoothedPulse
    from flexbeam_sim.model.transition import plan_steps
    eigh = _counted(monkeypatch, scipy.linalg, 'eigh')
    expm = _counted(monkeypatch, scipy.linalg, 'expm')
    dt = 5 * MS
    model = HermiteModel.build(BEAM, 8, dt, effects=Effects(damping=damping),
                               held_scheme='exponential')
    profile = SmoothedPulse(math.pi / 2, TE, 0.01 * TE)
    steps = int(round(1.2 * TE / dt))
    _, split = plan_steps(profile, dt, steps)
    pieces = sum(not isinstance(p, SmoothPiece) for step in split.values() for p in step)
    assert pieces == 3          # the ramps' three inner ends fall inside steps
    run = drive_profile(model, profile, steps)
    assert run.linear_steps > 0.9 * steps
    if damping:
        assert (len(eigh), len(expm)) == (0, 2 + pieces)
    else:
        assert (len(eigh), len(expm)) == (2, 0)


def test_a_bad_scheme_or_grid_is_refused():
    with pytest.raises(ValueError, match='held_scheme must be one of gauss, exponential'):
        HermiteModel.build(BEAM, 8, MS, held_scheme='exact')
    with pytest.raises(ValueError, match=f'at most {EXPONENTIAL_MAX_ELEMENTS} elements'):
        HermiteModel.build(BEAM, EXPONENTIAL_MAX_ELEMENTS + 1, MS, held_scheme='exponential')
