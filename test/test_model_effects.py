"""
One set of effect cases, run over every method of the table (as SciPy's test_ivp runs METHODS).

The power balance: the hub's work equals the change of kinetic plus strain energy for
every conservative combination of effects.  The Hermite model keeps it to rounding (its
Gauss steps conserve the Jacobi integral), the finite-difference methods to their
discretization, shrinking with the step; a method that does not model an effect refuses it
at compile time with the reason.  The thesis's own scheme (its published stencil and
Simpson's torque, as its program ran it) misses the balance by a fixed share that no
shorter step removes: a property of that scheme, held here so a change to it shows.
"""
import math
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.scene import load_scene
import numpy as np
import oracles
import pytest

BEAM = load_scene(Path(__file__).resolve().parent.parent / 'config' / 'scenes'
                  / 'thesis.yaml').beam.nondimensional()
W1 = oracles.cantilever_beta(1)[0] ** 2 * math.sqrt(BEAM.slenderness)
PERIOD = 2 * math.pi / W1
CONSERVATIVE = {
    'thesis': Effects(),
    'rayleigh': Effects(rotary_inertia=True),
    'payload': Effects(payload_mass=1.5, payload_inertia=0.05),
    'stiffening': Effects(centrifugal_stiffening=True),
    'extension': Effects(extension=True),
    'extension+payload+stiffening': Effects(extension=True, payload_mass=0.5,
                                            centrifugal_stiffening=True),
    'stiffening+payload+rotary': Effects(centrifugal_stiffening=True, payload_mass=1.0,
                                         rotary_inertia=True),
}
# what each method does not model, and the reason it gives (model/fd.py)
REFUSED = {'thesis': ('the thesis.s scheme models simple flexure only',
                      lambda e: e != Effects()),
           'fd-ghost': ('extension needs the staggered grid', lambda e: e.extension)}


def _refusal(method, effects):
    reason, refuses = REFUSED.get(method, ('', lambda e: False))
    return reason if refuses(effects) else None


@pytest.mark.parametrize('name', CONSERVATIVE)
@pytest.mark.parametrize('method', sorted(methods.METHODS))
def test_hub_work_equals_energy_change(method, name):
    effects = CONSERVATIVE[name]
    refusal = _refusal(method, effects)
    if refusal is not None:
        with pytest.raises(ValueError, match=refusal):
            methods.compile_model(BEAM, 20, PERIOD / 200, method, effects)
        return
    if method.startswith('hermite'):
        _exact_power_balance(effects, method)
    elif method == 'thesis':
        mismatch = _power_mismatch(method, effects)
        assert 0.05 < mismatch[1] < 0.07 and mismatch[1] == pytest.approx(mismatch[0], rel=1e-3)
    else:
        mismatch = _power_mismatch(method, effects)
        assert mismatch[1] < 2e-3
        assert mismatch[1] < 0.6 * mismatch[0]


def _exact_power_balance(effects, method):
    model = methods.compile_model(BEAM, 12, PERIOD / 50, method, effects)
    profile = SmoothedPulse(math.pi / 2, 2 * PERIOD, 0.5 * PERIOD)
    state = model.initial_state()
    energies, work = [model.energy(state)], 0.0
    for j in range(1, 150):
        model.step_angle(state, profile.angle(j * model.time_step))
        work += state.work
        energies.append(model.energy(state))
    scale = max(map(abs, energies))
    # the dense exponential rounds at the semi-discrete system's condition, a little above
    # the banded Gauss solve's
    tolerance = 1e-8 if method == 'hermite-exact' else 1e-9
    assert abs(work - (energies[-1] - energies[0])) < tolerance * scale
    # the work is the torque's: the mean torque times the angle turned, impulses apart
    assert abs(energies[-1] - energies[0]) > 1e-3 * scale


def _power_mismatch(method, effects):
    """Give |work - energy change| / peak energy at 200 and at 400 steps per period."""
    profile = SmoothedPulse(math.pi / 2, 2 * PERIOD, 0.5 * PERIOD)
    mismatch = []
    for steps_per_period in (200, 400):
        dt = PERIOD / steps_per_period
        model = methods.compile_model(BEAM, 20, dt, method, effects)
        state = model.initial_state()
        work, theta_prev = 0.0, 0.0
        energies = [model.energy(state)]
        for j in range(1, int(2.5 * steps_per_period) + 1):
            theta_before = state.theta
            torque = model.step_angle(state, profile.angle(j * dt))
            work += torque * 0.5 * (state.theta - theta_prev)
            theta_prev = theta_before
            energies.append(model.energy(state))
        mismatch.append(abs(work - (energies[-1] - energies[0])) / max(map(abs, energies)))
    return mismatch


@pytest.mark.parametrize('name', CONSERVATIVE)
def test_the_momentum_form_is_the_momentum(name):
    """momentum_form (what a product step's torque is built from) against momentum itself."""
    model = methods.compile_model(BEAM, 12, PERIOD / 50, 'hermite', CONSERVATIVE[name])
    rng = np.random.default_rng(3)
    n = model.n_bending
    for rate in (0.0, 0.7, -2.5):
        q, line = model.momentum_form(rate)
        for _ in range(3):
            y = 1e-2 * rng.standard_normal(2 * n)
            expected = model.momentum(y[:n], y[n:], rate)
            got = float(y @ q @ y + line @ y) + model.rigid_inertia * rate
            assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)
