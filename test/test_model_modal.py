"""The exact modal solution: modes, load factors, the pulse, the integrator."""
import math

from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import integrate
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import mode_shape
from flexbeam_sim.model.modal import pulse_residual_amplitude
from flexbeam_sim.model.modal import pulse_response
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np
import pytest
from scipy.integrate import quad

BEAM = load_beam(default_beam_file()).nondimensional()
ANGLE = math.pi / 2


def test_roots_satisfy_the_frequency_equation_for_60_modes():
    modes = ModalBeam.build(BEAM, 60)
    beta = modes.beta
    assert beta[:3] == pytest.approx([1.8751041, 4.6940911, 7.8547574], abs=1e-7)
    # cos(b) cosh(b) = -1, written so it does not overflow
    assert np.abs(np.cos(beta) + 1.0 / np.cosh(np.minimum(beta, 700))).max() < 1e-12
    assert np.all(np.diff(beta) > 2.8)
    assert beta[-1] == pytest.approx((60 - 0.5) * math.pi, abs=1e-12)


def test_mode_shapes_stay_orthonormal_and_finite_for_60_modes():
    modes = ModalBeam.build(BEAM, 60)
    x, w = np.polynomial.legendre.leggauss(400)
    x, w = 0.5 * (x + 1), 0.5 * w
    phi = modes.shapes(x)
    assert np.all(np.isfinite(phi))
    gram = (phi * w) @ phi.T
    assert np.abs(gram - np.eye(60)).max() < 1e-9
    assert np.abs(np.abs(modes.tip) - 2.0).max() < 1e-9
    # boundary conditions: clamped at 0, free at 1
    assert np.abs(mode_shape(modes.beta, [0.0], 0)).max() < 1e-9
    assert np.abs(mode_shape(modes.beta, [0.0], 1) / modes.beta[:, None]).max() < 1e-9
    assert np.abs(mode_shape(modes.beta, [1.0], 2) / modes.beta[:, None] ** 2).max() < 1e-9
    assert np.abs(mode_shape(modes.beta, [1.0], 3) / modes.beta[:, None] ** 3).max() < 1e-9


def test_load_factors_are_the_projection_of_r0_plus_x():
    modes = ModalBeam.build(BEAM, 10)
    for n in range(10):
        numeric, _ = quad(lambda x: (BEAM.hub_radius + x) * mode_shape(modes.beta[n], [x])[0, 0],
                          0, 1, limit=200)
        assert modes.load[n] == pytest.approx(numeric, rel=1e-9, abs=1e-13)


def test_body_force_series_converges_away_from_the_clamp_only():
    x = np.array([0.25, 0.5, 0.75])
    errors = [np.abs(ModalBeam.build(BEAM, n).body_force_series(x) - (BEAM.hub_radius + x)).max()
              for n in (4, 16, 64)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 2e-3
    # at the clamp every mode vanishes, so the series stays at 0, not r0*
    assert ModalBeam.build(BEAM, 64).body_force_series([0.0])[0] == pytest.approx(0.0, abs=1e-9)


def test_closed_form_pulse_agrees_with_the_piecewise_integrator():
    modes = ModalBeam.build(BEAM, 8)
    te = cancelling_final_time(modes.frequency[0], ANGLE, 6)
    rate = ANGLE / te
    t = np.linspace(0.0, 1.5 * te, 777)
    closed = pulse_response(modes, rate, te, t)
    stepped = integrate(modes, rectangular_pulse(rate, te), t)
    assert np.abs(closed.q - stepped.q).max() < 1e-12 * np.abs(closed.q).max() + 1e-15


def test_smooth_integrator_tends_to_the_pulse_as_the_ramps_vanish():
    modes = ModalBeam.build(BEAM, 4)
    te = cancelling_final_time(modes.frequency[0], ANGLE, 2)
    t = np.linspace(0.0, 1.2 * te, 400)
    exact = pulse_response(modes, ANGLE / te, te, t).tip_deflection
    errors = []
    for ramp in (400.0, 100.0, 25.0):
        pulse = SmoothedPulse(ANGLE, te + ramp, ramp)
        smooth = integrate(modes, pulse, t + 0.5 * ramp).tip_deflection
        errors.append(np.abs(smooth - exact).max() / np.abs(exact).max())
    # the ramps' offset from the jumps is first order in their length
    assert errors[0] > 2.5 * errors[1] > 6 * errors[2]
    assert errors[2] < 5e-3


def test_series_converges_as_terms_are_added():
    te = cancelling_final_time(ModalBeam.build(BEAM, 1).frequency[0], ANGLE, 6)
    t = np.linspace(0.0, 1.2 * te, 3000)
    tips = {n: pulse_response(ModalBeam.build(BEAM, n), ANGLE / te, te, t).tip_deflection
            for n in (2, 4, 8, 16, 64)}
    diffs = [np.abs(tips[n] - tips[64]).max() for n in (2, 4, 8, 16)]
    assert all(a > b for a, b in zip(diffs, diffs[1:]))
    assert diffs[2] < 2e-3 * np.abs(tips[64]).max()    # 8 terms, as the thesis found


def test_thesis_pulse_leaves_no_first_mode_residual():
    modes = ModalBeam.build(BEAM, 4)
    te = cancelling_final_time(modes.frequency[0], ANGLE, 6)
    rate = ANGLE / te
    peak = np.abs(pulse_response(modes, rate, te, np.linspace(0, te, 5000)).tip_deflection).max()
    residual = pulse_residual_amplitude(modes, rate, te)
    assert residual[0] * abs(modes.tip[0]) < 1e-9 * peak
    assert residual[1] > 1e-3 * peak          # other modes do ring
    # and a te in between leaves the largest first-mode residual
    te_bad = math.sqrt(4 * 6.5 ** 2 * math.pi ** 2 + ANGLE ** 2) / modes.frequency[0]
    bad = pulse_residual_amplitude(modes, ANGLE / te_bad, te_bad)
    expected = 2 * modes.load[0] * (ANGLE / te_bad) / modes.frequency[0]
    assert bad[0] == pytest.approx(expected, rel=1e-9)


def test_cancelling_time_generalises_to_mode_2():
    modes = ModalBeam.build(BEAM, 4)
    te = cancelling_final_time(modes.frequency[1], ANGLE, 3)
    residual = pulse_residual_amplitude(modes, ANGLE / te, te)
    assert residual[1] < 1e-12
    assert residual[0] > 1e-3
