"""
Fine grids without rounding loss (issue 25).

In double precision the Hermite bending stiffness loses digits as N^4
against the forces of the low modes, so that on the thesis pulse the error
grew from 0.14 % at N = 500 to 3.3 % at N = 2000 and a free beam's energy
drifted 2e-6.  From hermite.EXTENDED_FROM elements on, a held step keeps the
state and the bending stiffness in extended precision (docs/numerics.md).
"""
import math
from pathlib import Path

from flexbeam_sim.model import hermite
from flexbeam_sim.model import methods
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_response as exact_pulse
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim import settings as sim_settings
import numpy as np
import pytest

THESIS = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'thesis.yaml')
BEAM = THESIS.beam.nondimensional()
H = 1e-3 / THESIS.beam.time_scale          # the node's default step, 1 ms

needs_extended = pytest.mark.skipif(not hermite.HAS_EXTENDED,
                                    reason='no extended long double on this platform')


def _pulse_error(n: int, fraction: float = 0.3, method: str = 'hermite') -> float:
    modes = ModalBeam.build(BEAM, 60)
    te = cancelling_final_time(modes.frequency[0], math.pi / 2, 6)
    rate = (math.pi / 2) / te
    steps = int(round(fraction * te / H))
    sol = methods.simulate(BEAM, rectangular_pulse(rate, te), steps * H, method,
                           grid_points=n, time_step=H)
    exact = exact_pulse(modes, rate, te, sol.t).tip_deflection
    return methods.relative_error(sol.tip_deflection, exact)[0]


@needs_extended
def test_the_pulse_error_does_not_grow_with_the_grid():
    # the grid's error is gone by N = 250 (the time step's is left): finer
    # grids must not add rounding
    errors = [_pulse_error(n) for n in (250, 1000, 2000)]
    assert errors[2] <= errors[1] * (1 + 1e-4) and errors[1] <= errors[0] * (1 + 1e-4), errors


def _energy_drift(n: int, steps: int = 400) -> float:
    """Largest relative energy change of a beam released from its first mode's shape."""
    model = HermiteModel.build(BEAM, n, H)
    state = model.initial_state()
    # the exact cantilever mode at the nodes: an eigensolver's shape would carry
    # rounding noise in the stiffest modes
    b = 1.8751040687119611
    e = (math.cosh(b) + math.cos(b)) / (math.sinh(b) + math.sin(b))
    x = b * model.grid.position
    state.v[model.deflection_index] = 0.025 * (np.cosh(x) - np.cos(x)
                                               - e * (np.sinh(x) - np.sin(x)))
    state.v[model.slope_index] = 0.025 * b * (np.sinh(x) + np.sin(x)
                                              - e * (np.cosh(x) - np.cos(x)))
    start = model.energy(state)
    drift = 0.0
    for _ in range(steps):
        model.step_angle(state, 0.0)
        drift = max(drift, abs(model.energy(state) / start - 1.0))
    return drift


@needs_extended
def test_a_free_beam_keeps_its_energy_on_the_finest_grid():
    # in double: 9e-5 at N = 2000 and 5e-6 at 1000; with K x as a matrix product in
    # long double 2.4e-9 and 1.3e-10; from the elements' curvatures, rounding
    # (docs/numerics.md)
    assert _energy_drift(2000) <= 1e-12     # the target: 1e-9
    assert _energy_drift(1000) <= 1e-12


@needs_extended
def test_the_elementwise_bending_force_is_the_stiffness_matrix_product():
    # a random shape: no cancellation, so the double product is exact to rounding
    model = HermiteModel.build(BEAM, 200, H)
    x = np.random.default_rng(3).standard_normal(model.n_bending)
    force = model._extended_product(x.astype(hermite.EXTENDED))
    expected = model.stiffness.matvec(x)
    assert np.max(np.abs(force - expected)) <= 1e-14 * np.max(np.abs(expected))


def test_the_low_parts_follow_a_copy_and_lapse_when_the_state_is_rewritten():
    model = HermiteModel.build(BEAM, hermite.EXTENDED_FROM, H)
    state = model.initial_state()
    for j in range(1, 4):
        model.step_angle(state, 1e-4 * j)
    if model.extended_precision:
        assert state.low_parts() is not None
    twin = state.copy()
    for s in (state, twin):
        for j in range(4, 8):
            model.step_angle(s, 1e-4 * j)
    assert np.array_equal(state.v, twin.v) and np.array_equal(state.v_rate, twin.v_rate)
    model.set_flat_state(state, model.flat_state(state))
    assert state.low_parts() is None


def test_coarse_grids_stay_in_double():
    assert not HermiteModel.build(BEAM, hermite.EXTENDED_FROM - 1, H).extended_precision


def test_the_finite_differences_improve_up_to_their_cap():
    # over the whole pulse (1.2 te); beyond the cap the error grows again
    top = methods.MAX_GRID_POINTS['fd-staggered'][0]
    errors = [_pulse_error(n, 1.2, 'fd-staggered') for n in (top // 4, top // 2, top)]
    assert errors[2] <= errors[1] <= errors[0], errors


@pytest.mark.parametrize('method', ['thesis', 'fd-staggered', 'fd-ghost'])
def test_a_grid_beyond_the_cap_is_refused_with_the_reason(method):
    top = methods.MAX_GRID_POINTS[method][0]
    with pytest.raises(ValueError, match=f'above {top}.*N\\^4'):
        methods.compile_model(BEAM, top + 2, H, method)
    problem = sim_settings.check({'method': method, 'frame_id': 'world',
                                  'grid_points': top + 2})
    assert problem is not None and f"finest grid of method '{method}'" in problem, problem
    assert sim_settings.check({'method': method, 'frame_id': 'world', 'grid_points': top}) \
        is None
