"""
Self-checks of the independent physics oracles in oracles.py.

Each oracle is checked against known limits, published values, and an
independent discretisation written here (Hermite-cubic finite elements),
never against flexbeam_sim.
"""
import math

import numpy as np
import oracles
from oracles import breakaway_rate
from oracles import cantilever_beta
from oracles import cantilever_modes
from oracles import coulomb_spin_down
from oracles import encoder_reading
from oracles import first_order_lag_delay
from oracles import first_order_step
from oracles import kelvin_voigt_decay
from oracles import pi_velocity_step
from oracles import rayleigh_boundary_matrix
from oracles import rayleigh_cantilever_frequencies
from oracles import rigid_inertia
from oracles import rigid_torque
from oracles import rotating_cantilever_flapwise
from oracles import rotating_cantilever_frequencies
from oracles import ROTATING_CANTILEVER_TABLE
from oracles import sample_variance_bounds
from oracles import saturated_torque
from oracles import static_axial_stretch
from oracles import stick_slip_hub
from oracles import tip_mass_cantilever_frequencies
from oracles import tip_mass_frequency_equation
from oracles import viscous_spin_down
import pytest
from scipy.integrate import quad
from scipy.integrate import solve_bvp
from scipy.integrate import solve_ivp
from scipy.linalg import eigh
from scipy.linalg import eigvals
from scipy.optimize import brentq

# ---------------------------------------------------------------------------
# Independent reference: Hermite-cubic finite elements of a clamped-free beam
# ---------------------------------------------------------------------------
_GX, _GW = np.polynomial.legendre.leggauss(6)


def _fe_beam(s, n_el=80, rotary=False, spin=0.0, r0=0.0, mu=0.0, j=0.0):
    """
    K, M of s v'''' - spin^2 (P v')' (+ rotary inertia) with a tip body; clamp removed.

    Element matrices by 6-point Gauss quadrature.
    """
    h = 1.0 / n_el
    ndof = 2 * (n_el + 1)
    K = np.zeros((ndof, ndof))
    M = np.zeros((ndof, ndof))
    for e in range(n_el):
        x0 = e * h
        ke = np.zeros((4, 4))
        me = np.zeros((4, 4))
        for gx, gw in zip(_GX, _GW):
            xi = 0.5 * (gx + 1.0)
            w = 0.5 * gw * h
            N = np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, h * (xi - 2 * xi ** 2 + xi ** 3),
                          3 * xi ** 2 - 2 * xi ** 3, h * (-xi ** 2 + xi ** 3)])
            dN = np.array([-6 * xi + 6 * xi ** 2, h * (1 - 4 * xi + 3 * xi ** 2),
                           6 * xi - 6 * xi ** 2, h * (-2 * xi + 3 * xi ** 2)]) / h
            ddN = np.array([-6 + 12 * xi, h * (-4 + 6 * xi),
                            6 - 12 * xi, h * (-2 + 6 * xi)]) / h ** 2
            x = x0 + xi * h
            P = r0 * (1 - x) + 0.5 * (1 - x ** 2)
            ke += w * (s * np.outer(ddN, ddN) + spin ** 2 * P * np.outer(dN, dN))
            me += w * np.outer(N, N)
            if rotary:
                me += w * s * np.outer(dN, dN)
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += ke
        M[idx, idx] += me
    M[-2, -2] += mu
    M[-1, -1] += j
    return K[2:, 2:], M[2:, 2:]


def _fe_frequencies(n, **kw):
    K, M = _fe_beam(**kw)
    return _low_frequencies(K, M, n)


def _low_frequencies(K, M, n):
    # The lowest modes are the dominant ones of K^-1 M: solving M v = mu K v
    # keeps them accurate, where eigh(K, M) loses them to the stiff top of
    # the spectrum (relative error ~1e-5 at 120 elements).
    m = K.shape[0]
    mu = eigh(M, K, eigvals_only=True, subset_by_index=[m - n, m - 1])
    return np.sort(np.sqrt(1.0 / mu))


# ---------------------------------------------------------------------------
# Bernoulli-Euler roots
# ---------------------------------------------------------------------------

def test_cantilever_roots_match_the_classical_values():
    ref = [1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349, 14.1371683910]
    assert np.allclose(cantilever_beta(5), ref, rtol=0, atol=1e-9)
    b = cantilever_beta(40)
    assert np.allclose(b[5:], (np.arange(6, 41) - 0.5) * np.pi, atol=1e-6)


# ---------------------------------------------------------------------------
# 1. Rayleigh beam
# ---------------------------------------------------------------------------

def test_rayleigh_tends_to_bernoulli_euler_as_slenderness_vanishes():
    beta = cantilever_beta(4)
    for s in (1e-4, 1e-6, 1e-8, 1.0288e-7):
        ratio = rayleigh_cantilever_frequencies(s, 4) / (beta ** 2 * math.sqrt(s))
        assert np.all(ratio < 1.0)
        assert np.allclose(ratio, 1.0, atol=50 * s * beta[-1] ** 2)
    ratio = rayleigh_cantilever_frequencies(1e-10, 4) / (beta ** 2 * 1e-5)
    assert np.allclose(ratio, 1.0, atol=1e-7)


def _phi_prime_sq(beta):
    e = (math.cosh(beta) + math.cos(beta)) / (math.sinh(beta) + math.sin(beta))

    def dphi(x):
        return beta * (math.sinh(beta * x) + math.sin(beta * x)
                       - e * (math.cosh(beta * x) - math.cos(beta * x)))

    def phi(x):
        return (math.cosh(beta * x) - math.cos(beta * x)
                - e * (math.sinh(beta * x) - math.sin(beta * x)))
    num = quad(lambda x: dphi(x) ** 2, 0, 1, limit=200)[0]
    den = quad(lambda x: phi(x) ** 2, 0, 1, limit=200)[0]
    return num / den


def test_rayleigh_first_order_correction_is_the_rotary_inertia_quotient():
    # w^2 = w0^2 / (1 + s int X'^2 / int X^2) + O(s^2) (Rayleigh quotient
    # with the Bernoulli-Euler mode), so w/w0 = 1 - s/2 int Phi'^2 + O(s^2).
    s = 1e-6
    beta = cantilever_beta(3)
    w = rayleigh_cantilever_frequencies(s, 3)
    for k in range(3):
        expected = 1.0 - 0.5 * s * _phi_prime_sq(beta[k])
        got = w[k] / (beta[k] ** 2 * math.sqrt(s))
        assert abs(got - expected) < 20 * (s * beta[k] ** 2) ** 2 + 1e-12


@pytest.mark.parametrize('s', [1e-3, 1e-2, 0.05])
def test_rayleigh_matches_finite_elements_for_thick_beams(s):
    w = rayleigh_cantilever_frequencies(s, 4)
    fe = _fe_frequencies(4, s=s, n_el=120, rotary=True)
    # FE error O(h^4) plus the rounding of a stiff eigenproblem: ~1e-8
    assert np.allclose(w, fe, rtol=1e-6)


def test_rayleigh_four_by_four_determinant_vanishes_at_the_roots():
    s = 1e-3
    w = rayleigh_cantilever_frequencies(s, 3)
    for wk in w:
        m = rayleigh_boundary_matrix(s, wk)
        m = m / np.linalg.norm(m, axis=1, keepdims=True)
        m_off = rayleigh_boundary_matrix(s, 1.01 * wk)
        m_off = m_off / np.linalg.norm(m_off, axis=1, keepdims=True)
        assert abs(np.linalg.det(m)) < 1e-8 * abs(np.linalg.det(m_off))
        # and the null vector is a nontrivial mode: smallest singular value ~ 0
        sv = np.linalg.svd(m, compute_uv=False)
        assert sv[-1] < 1e-10 * sv[0]


def test_rayleigh_high_modes_do_not_overflow():
    w = rayleigh_cantilever_frequencies(1e-7, 60)
    assert np.all(np.isfinite(w)) and np.all(np.diff(w) > 0)


# ---------------------------------------------------------------------------
# 2. Tip mass
# ---------------------------------------------------------------------------

def test_tip_mass_published_value_unit_mass_ratio():
    # mu = 1, j = 0: beta_1 = 1.24792 (Blevins, Formulas for natural
    # frequency and mode shape, table 8-8 case of a cantilever with a tip mass).
    s = 1.0288e-7
    w = tip_mass_cantilever_frequencies(s, 1.0, 0.0, 1)[0]
    beta1 = (w / math.sqrt(s)) ** 0.5
    assert round(beta1, 4) == 1.2479


def test_tip_mass_published_five_modes_unit_mass_ratio():
    # beta_n^2 (= w_n / sqrt(s)) for mu = 1, j = 0: 1.557298, 16.25009,
    # 50.89584, 105.1983, 179.2320 -- the reference column of Table 1 of
    # "Frequency equation of flexural vibrating cantilever beam considering
    # the rotary inertial moment of an attached mass", Math. Probl. Eng.
    # 2017, article 1568019 (hindawi.com/journals/mpe/2017/1568019/tab1/).
    published = [1.557298, 16.25009, 50.89584, 105.1983, 179.2320]
    w = tip_mass_cantilever_frequencies(1.0, 1.0, 0.0, 5)
    assert np.allclose(w, published, rtol=0, atol=[1e-6, 1e-5, 1e-5, 1e-4, 1e-4])


def test_tip_mass_without_body_is_the_plain_cantilever():
    s = 2e-5
    assert np.allclose(tip_mass_cantilever_frequencies(s, 0.0, 0.0, 6),
                       cantilever_beta(6) ** 2 * math.sqrt(s), rtol=1e-12)


@pytest.mark.parametrize('mu,j', [(1.0, 0.0), (0.5, 0.01), (0.2, 0.1), (3.0, 0.05), (0.0, 0.2)])
def test_tip_mass_roots_solve_the_classical_frequency_equation(mu, j):
    betas = oracles.tip_mass_cantilever_beta(mu, j, 4)
    # independent root of the classical (unscaled) equation, bracketed around ours
    for b in betas:
        def f(z):
            return tip_mass_frequency_equation(z, mu, j) / math.cosh(z)
        r = brentq(f, b * (1 - 1e-3), b * (1 + 1e-3), xtol=1e-15)
        assert abs(r - b) < 1e-10
    # and no root of the classical equation is skipped below the 4th
    grid = np.linspace(0.01, betas[-1] - 1e-6, 20000)
    v = tip_mass_frequency_equation(grid, mu, j) / np.cosh(grid)
    assert np.count_nonzero(np.sign(v[1:]) != np.sign(v[:-1])) == 3


@pytest.mark.parametrize('mu,j', [(1.0, 0.0), (0.5, 0.02), (0.1, 0.3)])
def test_tip_mass_matches_finite_elements(mu, j):
    s = 1e-4
    w = tip_mass_cantilever_frequencies(s, mu, j, 4)
    fe = _fe_frequencies(4, s=s, n_el=120, mu=mu, j=j)
    assert np.allclose(w, fe, rtol=1e-6)


# ---------------------------------------------------------------------------
# 3. Rotating cantilever
# ---------------------------------------------------------------------------

def test_rotating_series_reproduces_the_published_table_to_4_digits():
    spins = list(range(13))
    table = rotating_cantilever_flapwise(spins)
    got = np.array([rotating_cantilever_frequencies(1.0, om, 0.0, 1)[0] for om in spins])
    assert np.all(np.abs(got - table) <= 0.5e-4 + 1e-9), got - table
    assert table[0] == ROTATING_CANTILEVER_TABLE[0] == 3.5160


def test_rotating_table_refuses_unpublished_spins():
    with pytest.raises(KeyError):
        rotating_cantilever_flapwise([2.5])


def test_rotating_without_spin_is_the_plain_cantilever():
    s = 1.0288e-7
    assert np.allclose(rotating_cantilever_frequencies(s, 0.0, 0.125, 5),
                       cantilever_beta(5) ** 2 * math.sqrt(s), rtol=1e-10)


@pytest.mark.parametrize('om,r0', [(3.0, 0.0), (8.0, 0.125), (12.0, 1.0), (5.0, 3.0)])
def test_rotating_matches_finite_elements_with_geometric_stiffness(om, r0):
    w = rotating_cantilever_frequencies(1.0, om, r0, 3)
    fe = _fe_frequencies(3, s=1.0, n_el=100, spin=om, r0=r0)
    assert np.allclose(w, fe, rtol=1e-6)


def test_rotating_units_scale_with_slenderness():
    # the table is in units sqrt(EI/(m L^4)) = sqrt(s) c/L
    s = 1.0288e-7
    rs = math.sqrt(s)
    w = rotating_cantilever_frequencies(s, 6.0 * rs, 0.0, 2)
    assert np.allclose(w / rs, rotating_cantilever_frequencies(1.0, 6.0, 0.0, 2), rtol=1e-10)
    assert abs(w[0] / rs - ROTATING_CANTILEVER_TABLE[6]) < 0.5e-4


def test_rotating_in_plane_is_the_flapwise_minus_spin_squared():
    s, om, r0 = 1e-6, 4e-3, 0.125
    flap = rotating_cantilever_frequencies(s, om, r0, 3)
    inpl = rotating_cantilever_frequencies(s, om, r0, 3, in_plane=True)
    assert np.allclose(inpl ** 2, flap ** 2 - om ** 2, rtol=1e-12)
    # independent: finite elements of K + K_geo - spin^2 M
    K, M = _fe_beam(s=s, n_el=100, spin=om, r0=r0)
    fe = _low_frequencies(K - om ** 2 * M, M, 3)
    assert np.allclose(inpl, fe, rtol=1e-6)
    # stiffening keeps the in-plane frequency above the unstiffened one
    bare = np.sqrt(np.maximum(cantilever_beta(3) ** 4 * s - om ** 2, 0))
    assert np.all(inpl > bare)


# ---------------------------------------------------------------------------
# 4. Static axial stretch
# ---------------------------------------------------------------------------

@pytest.mark.parametrize('r0', [0.0, 0.125, 2.0])
def test_axial_stretch_small_spin_expansion(r0):
    x = np.linspace(0, 1, 11)
    u1 = r0 * (x - x ** 2 / 2) + x / 2 - x ** 3 / 6
    for k in (1e-2, 3e-2):
        u = static_axial_stretch(k, r0, x)
        # leading order k^2 u1, next O(k^4)
        assert np.allclose(u, k ** 2 * u1, atol=k ** 4 * (1 + r0))
        assert np.max(np.abs(u - k ** 2 * u1)) > 0.1 * k ** 4 * 0.3
    # the series branch and the closed form agree where they meet
    k = 1e-3
    closed = r0 * np.cos(k * x) + (1 + r0 * k * math.sin(k)) / (k * math.cos(k)) \
        * np.sin(k * x) - r0 - x
    assert np.allclose(static_axial_stretch(k * 0.999, r0, x) / 0.999 ** 2, closed,
                       rtol=1e-5, atol=1e-18)
    # thesis tip: u(1) = k^2 (r0/2 + 1/3)
    assert static_axial_stretch(1e-4, r0, 1.0) == pytest.approx(1e-8 * (r0 / 2 + 1 / 3),
                                                                rel=1e-7)


@pytest.mark.parametrize('k,r0', [(0.3, 0.125), (1.2, 0.5), (1.5, 0.0)])
def test_axial_stretch_solves_the_boundary_value_problem(k, r0):
    x = np.linspace(0, 1, 201)
    sol = solve_bvp(lambda t, y: np.vstack([y[1], -k ** 2 * (r0 + t + y[0])]),
                    lambda ya, yb: np.array([ya[0], yb[1]]), x, np.zeros((2, x.size)),
                    tol=1e-10, max_nodes=100000)
    assert sol.success
    assert np.allclose(static_axial_stretch(k, r0, x), sol.sol(x)[0], rtol=1e-6, atol=1e-9)


def test_axial_stretch_zero_spin_and_resonance():
    assert np.all(static_axial_stretch(0.0, 0.1, np.linspace(0, 1, 5)) == 0)
    assert abs(static_axial_stretch(math.pi / 2 - 1e-6, 0.0, 1.0)) > 1e5


# ---------------------------------------------------------------------------
# 5. Kelvin-Voigt damping
# ---------------------------------------------------------------------------

@pytest.mark.parametrize('eta,w', [(1e-3, 2.0), (0.1, 5.0), (1.0, 0.7), (0.0, 3.0)])
def test_kelvin_voigt_matches_the_modal_eigenvalues(eta, w):
    sigma, wd = kelvin_voigt_decay(eta, w)
    ev = eigvals(np.array([[0.0, 1.0], [-w ** 2, -eta * w ** 2]]))
    ev = ev[np.argmax(ev.imag)]
    assert -ev.real == pytest.approx(sigma, rel=1e-12, abs=1e-15)
    assert ev.imag == pytest.approx(wd, rel=1e-12)
    assert sigma == pytest.approx(eta * w ** 2 / 2)


def test_kelvin_voigt_overdamped_gives_the_slow_rate():
    eta, w = 1.0, 4.0          # zeta = 2
    sigma, wd = kelvin_voigt_decay(eta, w)
    ev = np.sort(np.real(eigvals(np.array([[0.0, 1.0], [-w ** 2, -eta * w ** 2]]))))
    assert wd == 0.0 and sigma == pytest.approx(-ev[-1], rel=1e-12)


def test_kelvin_voigt_is_vectorised():
    sigma, wd = kelvin_voigt_decay(0.01, np.array([1.0, 2.0, 3.0]))
    assert sigma.shape == (3,) and np.allclose(sigma, 0.005 * np.array([1, 4, 9]))


# ---------------------------------------------------------------------------
# 6. Rigid arm
# ---------------------------------------------------------------------------

def test_rigid_inertia_is_the_integral():
    ih, r0, mu, j = 0.091146, 0.125, 0.3, 0.02
    beam = quad(lambda x: (r0 + x) ** 2, 0, 1)[0]
    assert rigid_inertia(ih, r0) == pytest.approx(ih + beam, rel=1e-14)
    assert rigid_inertia(ih, r0, mu, j) == pytest.approx(ih + beam + mu * (1 + r0) ** 2 + j,
                                                         rel=1e-14)
    # thesis values: It* = 0.091146 + 1.423177...
    assert rigid_inertia(ih, r0) == pytest.approx(0.091146 + (1.125 ** 3 - 0.125 ** 3) / 3)


def test_rigid_torque_is_inertia_times_acceleration():
    acc = np.array([0.0, 1e-9, -2e-9])
    assert np.allclose(rigid_torque(0.1, 0.0, acc), (0.1 + 1 / 3) * acc, rtol=1e-14)
    assert rigid_torque(0.1, 0.0, 2.0, 1.0, 0.5) == pytest.approx((0.1 + 1 / 3 + 1 + 0.5) * 2)


# ---------------------------------------------------------------------------
# 7. A real arm: friction, actuator, sensors (checked by direct integration)
# ---------------------------------------------------------------------------

def _integrate(rhs, y0, t_end, events=None):
    return solve_ivp(rhs, (0.0, t_end), y0, events=events, rtol=1e-10, atol=1e-12,
                     dense_output=True, max_step=t_end / 200)


def test_viscous_spin_down_solves_the_ode():
    j, c = 0.02, 0.005
    t = np.linspace(0.0, 10.0, 11)
    sol = _integrate(lambda _, y: [-c / j * y[0]], [1.5], 10.0)
    assert np.allclose(viscous_spin_down(1.5, c, j, t), sol.sol(t)[0], rtol=1e-7)


@pytest.mark.parametrize('rate0', [2.0, -2.0])
def test_coulomb_spin_down_solves_the_ode_and_stays_stopped(rate0):
    j, f = 0.02, 0.004
    stop = j * abs(rate0) / f

    def stopped(_, y):
        return y[0]
    stopped.terminal = True
    sol = _integrate(lambda _, y: [-f / j * math.copysign(1.0, rate0)], [rate0], 2 * stop,
                     events=stopped)
    assert sol.t_events[0][0] == pytest.approx(stop, rel=1e-9)
    t = np.linspace(0.0, 0.99 * stop, 9)
    assert np.allclose(coulomb_spin_down(rate0, f, j, t), sol.sol(t)[0], atol=1e-9)
    assert np.all(coulomb_spin_down(rate0, f, j, [stop, 1.5 * stop, 3 * stop]) == 0.0)


def test_breakaway_rate_is_zero_until_the_breakaway_torque_then_integrates_the_ode():
    ramp, fc, fs, j = 0.5, 0.01, 0.02, 0.03
    tb = fs / ramp
    assert np.all(breakaway_rate(np.linspace(0, tb, 5), ramp, fc, fs, j) == 0.0)
    sol = solve_ivp(lambda t, y: [(ramp * t - fc) / j], (tb, 3 * tb), [0.0], rtol=1e-11,
                    atol=1e-13, dense_output=True)
    t = np.linspace(tb, 3 * tb, 7)
    assert np.allclose(breakaway_rate(t, ramp, fc, fs, j), sol.sol(t)[0], atol=1e-10)


def test_cantilever_modes_couplings_by_quadrature_and_completeness():
    r0, s = 0.125, 1e-3
    w, b = cantilever_modes(r0, s, 40)
    beta = cantilever_beta(3)
    for n in range(3):
        k = (math.cosh(beta[n]) + math.cos(beta[n])) / (math.sinh(beta[n]) + math.sin(beta[n]))

        def shape(x, bn=beta[n], k=k):
            return (math.cosh(bn * x) - math.cos(bn * x)
                    - k * (math.sinh(bn * x) - math.sin(bn * x)))
        assert quad(lambda x: shape(x) ** 2, 0, 1, epsabs=1e-12)[0] == pytest.approx(1.0, rel=1e-9)
        assert quad(lambda x: (r0 + x) * shape(x), 0, 1, epsabs=1e-12)[0] == pytest.approx(
            b[n], rel=1e-9)
        assert w[n] == pytest.approx(beta[n] ** 2 * math.sqrt(s), rel=1e-14)
    # the modes are complete: sum b_n^2 tends to int (r0 + x)^2 dx (a tail of 4 r0^2 / (pi^2 n))
    assert np.sum(b ** 2) == pytest.approx(((r0 + 1) ** 3 - r0 ** 3) / 3, rel=5e-4)


@pytest.mark.parametrize('torque', [0.003, -0.0081, 0.0089])
def test_stick_slip_hub_slides_to_rest_and_sticks_below_breakaway(torque):
    j, fc, fs, rate0 = 0.02, 0.006, 0.009, 0.4 * math.copysign(1.0, -torque)
    stop = j * abs(rate0) / (abs(torque) + fc)         # decelerated by |u| + Fc
    theta, rate, events = stick_slip_hub(3 * stop, rate0, torque, fc, fs, j)
    assert [kind for _, kind in events] == ['stick']
    assert events[0][0] == pytest.approx(stop, rel=1e-9)
    assert rate == 0.0 and theta == pytest.approx(0.5 * rate0 * stop, rel=1e-9)


def test_stick_slip_hub_turns_back_above_breakaway():
    j, fc, fs, u, rate0 = 0.02, 0.006, 0.009, 0.0105, -0.4
    stop = j * abs(rate0) / (u + fc)
    theta, rate, events = stick_slip_hub(3 * stop, rate0, u, fc, fs, j)
    assert [kind for _, kind in events] == ['stick', 'slip']
    assert rate == pytest.approx((u - fc) / j * 2 * stop, rel=1e-9)
    assert theta == pytest.approx(0.5 * rate0 * stop + 0.5 * (u - fc) / j * (2 * stop) ** 2,
                                  rel=1e-9)


def test_stick_slip_hub_with_a_beam_and_no_friction_is_the_modal_superposition():
    # M y'' + K y = (u, 0, ...): solved by the generalized eigenvectors instead
    w, b = cantilever_modes(0.125, 1e-3, 4)
    j, u, rate0, t_end = 2.0, 0.01, 0.05, 300.0
    theta, rate, events = stick_slip_hub(t_end, rate0, u, 0.0, 0.0, j, 0.0, w, b)
    assert events == []
    mass = np.eye(5)
    mass[0, 0], mass[0, 1:], mass[1:, 0] = j, b, b
    lam, phi = eigh(np.diag(np.concatenate([[0.0], w ** 2])), mass)
    force = phi[0] * u                       # modal forces, Phi^T (u, 0, ...)
    speed0 = phi.T @ mass @ np.concatenate([[rate0], np.zeros(4)])
    eta, eta_rate = np.empty(5), np.empty(5)
    for k in range(5):
        if abs(lam[k]) < 1e-12:              # the rigid-body mode
            eta[k] = speed0[k] * t_end + 0.5 * force[k] * t_end ** 2
            eta_rate[k] = speed0[k] + force[k] * t_end
        else:
            om = math.sqrt(lam[k])
            eta[k] = speed0[k] / om * math.sin(om * t_end) \
                + force[k] / lam[k] * (1 - math.cos(om * t_end))
            eta_rate[k] = speed0[k] * math.cos(om * t_end) + force[k] / om * math.sin(om * t_end)
    assert theta == pytest.approx((phi @ eta)[0], rel=1e-9)
    assert rate == pytest.approx((phi @ eta_rate)[0], rel=1e-9)


def test_saturated_torque_clips_and_passes_small_commands():
    assert np.array_equal(saturated_torque([-3.0, -0.5, 0.0, 0.7, 9.0], 1.0),
                          [-1.0, -0.5, 0.0, 0.7, 1.0])


def test_first_order_lag_delay_integrates_what_the_step_response_lacks():
    f = 400.0
    tau = 1.0 / (2 * math.pi * f)
    for t in (0.1 * tau, tau, 3 * tau, 40 * tau):
        lacking = quad(lambda s: 1.0 - first_order_step(s, f), 0.0, t, epsabs=1e-16)[0]
        assert first_order_lag_delay(t, f) == pytest.approx(lacking, rel=1e-10)
    assert first_order_lag_delay(40 * tau, f) == pytest.approx(tau, rel=1e-15)


def test_first_order_step_solves_the_ode():
    f = 40.0
    tau = 1.0 / (2 * math.pi * f)
    sol = _integrate(lambda _, y: [(1.0 - y[0]) / tau], [0.0], 5 * tau)
    t = np.linspace(0, 5 * tau, 11)
    assert np.allclose(first_order_step(t, f), sol.sol(t)[0], atol=1e-9)
    assert first_order_step(tau, f) == pytest.approx(1 - math.exp(-1))


@pytest.mark.parametrize('damping', [0.5, 1.0, 2.0])
def test_pi_velocity_step_solves_the_loop_ode(damping):
    f, j = 3.0, 0.04
    w = 2 * math.pi * f
    kp, ki = 2 * damping * w * j, w * w * j

    def loop(_, y):            # y = (rate, integral of the error)
        e = 1.0 - y[0]
        return [(kp * e + ki * y[1]) / j, e]
    t = np.linspace(0.0, 1.0, 21)
    sol = _integrate(loop, [0.0, 0.0], 1.0)
    assert np.allclose(pi_velocity_step(t, f, damping), sol.sol(t)[0], atol=1e-8)


def test_pi_velocity_step_critically_damped_closed_form():
    f = 2.0
    w = 2 * math.pi * f
    t = np.linspace(0.0, 2.0, 9)
    # (2 w s + w^2) / (s + w)^2 by partial fractions: 1 - e^{-wt} + w t e^{-wt}
    assert np.allclose(pi_velocity_step(t, f, 1.0), 1 - np.exp(-w * t) + w * t * np.exp(-w * t),
                       atol=1e-12)


def test_sample_variance_bounds_hold_the_variance_as_often_as_they_say():
    rng = np.random.default_rng(3)
    sigma, n, p = 0.3, 200, 0.05
    lo, hi = sample_variance_bounds(sigma, n, p)
    assert lo < sigma ** 2 < hi
    variances = np.mean((sigma * rng.standard_normal((4000, n))) ** 2, axis=1)
    outside = np.mean((variances < lo) | (variances > hi))
    assert 0.03 < outside < 0.07
    lo2, hi2 = sample_variance_bounds(sigma, 100 * n, p)
    assert lo < lo2 < sigma ** 2 < hi2 < hi


def test_encoder_reading_counts_whole_steps():
    res = 2 * math.pi / 1000
    angles = np.array([0.0, 0.4 * res, 0.999 * res, 1.0 * res, 7.5 * res, -0.2 * res])
    assert np.allclose(encoder_reading(angles, 1000) / res, [0, 0, 0, 1, 7, -1])


@pytest.mark.parametrize('form', ['consistent', 'thesis'])
def test_rotating_rayleigh_at_rest_is_the_rayleigh_beam(form):
    s = 4e-3
    got = oracles.rotating_rayleigh_in_plane_frequencies(s, 0.0, 0.125, 3, form)
    assert np.allclose(got, rayleigh_cantilever_frequencies(s, 3), rtol=1e-7)


@pytest.mark.parametrize('ratio', [5.0, 12.0])
def test_rotating_rayleigh_of_a_slender_beam_is_the_frobenius_solution(ratio):
    # s -> 0: the rotary inertia vanishes, the in-plane stiffened
    # Bernoulli-Euler beam (a power series, written independently) is left
    s = 1e-10
    spin = ratio * math.sqrt(s)
    got = oracles.rotating_rayleigh_in_plane_frequencies(s, spin, 0.125, 3)
    expected = oracles.rotating_cantilever_frequencies(s, spin, 0.125, 3, in_plane=True)
    assert np.allclose(got, expected, rtol=1e-7)


def test_rotating_rayleigh_forms_differ_by_the_spin_slope_term():
    # the thesis form is the consistent one with w^2 -> w^2 + spin^2 in the
    # rotary-inertia terms: lower, and by more as the spin grows
    s = 4e-3
    gaps = [oracles.rotating_rayleigh_in_plane_frequencies(s, k * math.sqrt(s), 0.125, 1,
                                                           'thesis')[0]
            / oracles.rotating_rayleigh_in_plane_frequencies(s, k * math.sqrt(s), 0.125, 1)[0]
            - 1.0 for k in (1.0, 4.0, 8.0)]
    assert gaps[0] < 0.0 and gaps[2] < gaps[1] < gaps[0], gaps


def test_free_hub_with_no_hub_is_the_pinned_free_beam():
    # j = r0 = 0: the beam pinned at its root, tan b = tanh b
    s = 1e-4
    roots = [brentq(lambda b: math.tan(b) - math.tanh(b), (k + 1.0) * math.pi + 0.1,
                    (k + 1.0) * math.pi + 0.5 * math.pi - 1e-9) for k in range(3)]
    got = oracles.free_hub_frequencies(s, 0.0, 0.0, 3)
    assert np.allclose(got, np.array(roots) ** 2 * math.sqrt(s), rtol=1e-10)


@pytest.mark.parametrize('mu, j', [(0.0, 0.0), (1.5, 0.1)])
def test_free_hub_of_great_inertia_is_the_clamped_beam(mu, j):
    s = 1e-4
    got = oracles.free_hub_frequencies(s, 1e8, 0.125, 3, mu, j)
    assert np.allclose(got, tip_mass_cantilever_frequencies(s, mu, j, 3), rtol=1e-7)
