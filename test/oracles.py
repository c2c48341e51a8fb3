"""
Independent physics oracles for the flexbeam_sim tests.

Nothing here imports flexbeam_sim: these functions are the reference that
the finite-difference model is checked against (issue 6).  Every function
works in the nondimensional variables of the thesis (eq. 3.2): x in [0, 1]
(units of L), time in units of L/c with c = sqrt(E/rho), slenderness
s = I* = I/(A L^2).  A clamped-free Bernoulli-Euler beam then has the
frequencies w_n = beta_n^2 sqrt(s), cosh(beta) cos(beta) = -1.

Functions
---------
cantilever_beta(n)                               Bernoulli-Euler roots beta_n
rayleigh_cantilever_frequencies(s, n)            Rayleigh beam (rotary inertia)
tip_mass_cantilever_frequencies(s, mu, j, n)     B-E beam with a tip body
tip_mass_frequency_equation(beta, mu, j)         the classical frequency equation
rotating_cantilever_flapwise(spin_ratio_list)    published table, Omega = 0..12
ROTATING_CANTILEVER_TABLE                        that table as a dict
rotating_cantilever_frequencies(s, spin, hub_radius, n, in_plane)
                                                 Frobenius series solution
rotating_rayleigh_in_plane_frequencies(s, spin, hub_radius, n, form)
                                                 spinning Rayleigh beam, in plane
free_hub_frequencies(s, hub_inertia, hub_radius, n, mu=0, j=0)
                                                 beam (and tip body) on a free hub
static_axial_stretch(spin, hub_radius, x)        steady axial deflection
kelvin_voigt_decay(eta, w)                       decay rate and damped frequency
rigid_torque(hub_inertia, hub_radius, accel, mass_ratio=0, inertia_ratio=0)
rigid_inertia(hub_inertia, hub_radius, mass_ratio=0, inertia_ratio=0)
viscous_spin_down(rate0, viscous, inertia, t)    free hub under viscous friction
coulomb_spin_down(rate0, coulomb, inertia, t)    free hub under Coulomb friction
breakaway_rate(t, ramp, coulomb, breakaway, inertia)  hub at rest under a torque ramp
saturated_torque(command, limit)                 the clipped torque
first_order_step(t, bandwidth)                   torque lag's step response
first_order_lag_delay(t, bandwidth)              how long that response trails the step
pi_velocity_step(t, bandwidth, damping)          PI velocity loop on a rigid inertia
sample_variance_bounds(sigma, n, p)              chi-square interval of a sample variance
encoder_reading(angle, counts)                   an incremental encoder's angle
cantilever_modes(hub_radius, s, n)               frequencies and hub couplings of the modes
stick_slip_hub(t_end, rate0, torque, Fc, Fs, J, c, w, b)
                                                 event-driven stick-slip of a hub (and beam)

The self-checks are in test_oracles.py.
"""
import math

import numpy as np
from scipy.optimize import brentq

__all__ = [
    'cantilever_beta', 'rayleigh_cantilever_frequencies',
    'tip_mass_cantilever_frequencies', 'tip_mass_frequency_equation',
    'rotating_cantilever_flapwise', 'ROTATING_CANTILEVER_TABLE',
    'rotating_cantilever_frequencies', 'rotating_rayleigh_in_plane_frequencies',
    'free_hub_frequencies', 'static_axial_stretch',
    'kelvin_voigt_decay', 'rigid_torque', 'rigid_inertia',
    'viscous_spin_down', 'coulomb_spin_down', 'breakaway_rate', 'saturated_torque',
    'first_order_step', 'pi_velocity_step', 'sample_variance_bounds', 'encoder_reading',
    'cantilever_modes', 'stick_slip_hub', 'first_order_lag_delay',
]


# ---------------------------------------------------------------------------
# Root finding helper
# ---------------------------------------------------------------------------

def _scan_roots(f, lo, step, n, hi_max, refine=brentq):
    """
    First n roots of f on (lo, hi_max) by a sign-change scan + brentq.

    f must be vectorised over a numpy array.  The scan step must be small
    compared with the root spacing (callers scan in a wavenumber variable,
    where the spacing is about pi).
    """
    roots = []
    a = lo
    while len(roots) < n and a < hi_max:
        grid = a + step * np.arange(0, 401)
        vals = f(grid)
        for k in range(len(grid) - 1):
            va, vb = vals[k], vals[k + 1]
            if not (np.isfinite(va) and np.isfinite(vb)):
                continue
            if va == 0.0:
                roots.append(grid[k])
            elif va * vb < 0.0:
                roots.append(refine(lambda z: float(f(np.array([z]))[0]),
                                    grid[k], grid[k + 1], xtol=1e-14, rtol=1e-14,
                                    maxiter=200))
            if len(roots) >= n:
                break
        a = grid[-1]
    if len(roots) < n:
        raise RuntimeError(f'found only {len(roots)} of {n} roots below {hi_max}')
    return np.array(roots[:n])


# ---------------------------------------------------------------------------
# Bernoulli-Euler cantilever
# ---------------------------------------------------------------------------

def cantilever_beta(n):
    """First n roots of cosh(b) cos(b) = -1, written 1/cosh(b) + cos(b) = 0."""
    def f(b):
        return np.cos(b) + 1.0 / np.cosh(b)
    return _scan_roots(f, 0.5, 0.05, n, 10.0 + 4.0 * n)


# ---------------------------------------------------------------------------
# 1. Rayleigh beam (rotary inertia, no shear)
# ---------------------------------------------------------------------------
# Energies (nondimensional): T = 1/2 int(v_t^2 + s v_t'^2), V = 1/2 s int v''^2.
# Hamilton's principle, integrating by parts in t and x:
#   field:   s v'''' - s v_tt'' + v_tt = 0
#   x = 1:   coefficient of dv':  -s v''            = 0  ->  X''(1) = 0
#            coefficient of dv :   s v''' - s v_tt'  = 0  ->  X'''(1) + w^2 X'(1) = 0
# With v = X exp(i w t):  s X'''' + w^2 s X'' - w^2 X = 0.
# X = exp(k x): s k^4 + w^2 s k^2 - w^2 = 0, roots k = +-a, +-i b with
#   b^2 - a^2 = w^2,  a^2 b^2 = w^2 / s,  i.e. w^2 = s b^4 / (1 + s b^2).
# a^2 > 0 always (no cut-off: there is no shear), so the general solution is
#   X = C1 cosh ax + C2 sinh ax + C3 cos bx + C4 sin bx.

def _rayleigh_wab(s, b):
    w2 = s * b ** 4 / (1.0 + s * b ** 2)
    a = np.sqrt(b ** 2 - w2)
    return np.sqrt(w2), a, b


def _rayleigh_matrix(s, b):
    """
    Build the full 4x4 boundary matrix on (C1..C4).

    Every column is divided by cosh(a) where it carries cosh/sinh (so it never
    overflows) and rows are scaled by powers of a, b to keep entries O(1).
    """
    w, a, b = _rayleigh_wab(s, b)
    w2 = w ** 2
    t = np.tanh(a)
    e = 1.0 / np.cosh(a)
    c, sn = np.cos(b), np.sin(b)
    # Rows: X(0), X'(0), X''(1), X'''(1) + w^2 X'(1).  Columns for cosh, sinh
    # are divided by cosh(a): C1 = D1 / cosh(a), C2 = D2 / cosh(a).
    z = np.zeros_like(b)
    one = np.ones_like(b)
    m = np.array([
        [e, z, one, z],
        [z, a * e, z, b * one],
        [a ** 2 * one, a ** 2 * t, -b ** 2 * c, -b ** 2 * sn],
        [a ** 3 * t + w2 * a * t, a ** 3 * one + w2 * a * one,
         b ** 3 * sn - w2 * b * sn, -b ** 3 * c + w2 * b * c],
    ])
    return m


def _rayleigh_det(s, b):
    """
    Clamped columns eliminated analytically: C3 = -C1, C4 = -(a/b) C2.

    X = C1 (cosh ax - cos bx) + C2 (sinh ax - (a/b) sin bx).  Rows X''(1)
    and X'''(1) + w^2 X'(1), divided by cosh(a) and by b^2, b^3.
    """
    w, a, b = _rayleigh_wab(s, b)
    w2 = w ** 2
    t = np.tanh(a)
    e = 1.0 / np.cosh(a)
    c, sn = np.cos(b), np.sin(b)
    # X''(1)/cosh(a)
    m11 = a ** 2 + b ** 2 * c * e
    m12 = a ** 2 * t + a * b * sn * e
    # (X'''(1) + w^2 X'(1)) / cosh(a)
    m21 = a ** 3 * t - b ** 3 * sn * e + w2 * (a * t + b * sn * e)
    m22 = a ** 3 + a * b ** 2 * c * e + w2 * (a - a * c * e)
    return (m11 * m22 - m12 * m21) / (b ** 5)


def rayleigh_cantilever_frequencies(s, n):
    """
    First n natural frequencies (units c/L) of the clamped-free Rayleigh beam.

    s is the slenderness I/(A L^2).  Roots are found in the bending
    wavenumber b (b -> beta_n of the Bernoulli-Euler beam as s -> 0, spacing
    about pi) and converted by w^2 = s b^4 / (1 + s b^2).
    """
    s = float(s)
    if s <= 0.0:
        raise ValueError('slenderness must be positive')
    bs = _scan_roots(lambda b: _rayleigh_det(s, b), 0.3, 0.02, n, 20.0 + 4.0 * n)
    return _rayleigh_wab(s, bs)[0]


def rayleigh_boundary_matrix(s, w):
    """
    Return the 4x4 boundary matrix at frequency w.

    For tests: its determinant vanishes at the natural frequencies.
    """
    # invert w^2 = s b^4/(1 + s b^2):  s b^4 - w^2 s b^2 - w^2 = 0
    b2 = (w ** 2 * s + math.sqrt(w ** 4 * s ** 2 + 4.0 * s * w ** 2)) / (2.0 * s)
    return _rayleigh_matrix(s, np.array(math.sqrt(b2)))


# ---------------------------------------------------------------------------
# 2. Bernoulli-Euler cantilever with a tip body (mass mu, rotary inertia j)
# ---------------------------------------------------------------------------
# T = 1/2 int v_t^2 + 1/2 mu v_t(1)^2 + 1/2 j v_t'(1)^2,  V = 1/2 s int v''^2.
# Boundary terms of Hamilton's principle at x = 1:
#   dv'(1):  -s v''(1) - j v_tt'(1) = 0   ->  s X''(1)  =  j w^2 X'(1)
#   dv(1) :   s v'''(1) - mu v_tt(1) = 0  ->  s X'''(1) = -mu w^2 X(1)
# with w^2 = s beta^4 these are X'' = j beta^4 X', X''' = -mu beta^4 X.
# X = C1 (cosh - cos)(bx) + C2 (sinh - sin)(bx) satisfies the clamp.

def _tip_mass_det(b, mu, j):
    e = 1.0 / np.cosh(b)
    t = np.tanh(b)
    c, sn = np.cos(b) * e, np.sin(b) * e        # scaled by 1/cosh(b)
    ch, sh = 1.0, t
    # row 1: (X'' - j b^4 X') / (b^2 cosh b)
    m11 = (ch + c) - j * b ** 3 * (sh + sn)
    m12 = (sh + sn) - j * b ** 3 * (ch - c)
    # row 2: (X''' + mu b^4 X) / (b^3 cosh b)
    m21 = (sh - sn) + mu * b * (ch - c)
    m22 = (ch + c) + mu * b * (sh - sn)
    return m11 * m22 - m12 * m21


def tip_mass_frequency_equation(beta, mass_ratio, inertia_ratio):
    """
    Evaluate the classical frequency equation of a cantilever with a tip body.

    Not scaled; use for moderate beta:
    1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b)
      - j b^3 (cosh b sin b + sinh b cos b) + mu j b^4 (1 - cos b cosh b).
    """
    b, mu, j = beta, mass_ratio, inertia_ratio
    return (1 + np.cos(b) * np.cosh(b)
            + mu * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))
            - j * b ** 3 * (np.cosh(b) * np.sin(b) + np.sinh(b) * np.cos(b))
            + mu * j * b ** 4 * (1 - np.cos(b) * np.cosh(b)))


def tip_mass_cantilever_beta(mass_ratio, inertia_ratio, n):
    mu, j = float(mass_ratio), float(inertia_ratio)
    if mu < 0 or j < 0:
        raise ValueError('tip mass and inertia must be >= 0')
    return _scan_roots(lambda b: _tip_mass_det(b, mu, j), 0.02, 0.01, n, 20.0 + 4.0 * n)


def tip_mass_cantilever_frequencies(s, mass_ratio, inertia_ratio, n):
    """
    Return the first n natural frequencies (units c/L) of a cantilever with a tip body.

    The beam is a clamped-free Bernoulli-Euler beam; the body sits at x = 1.

    mass_ratio mu = m/(rho A L), inertia_ratio j = J/(rho A L^3) (rotary
    inertia of the body about the beam's end, i.e. the inertia that
    multiplies v_t'(1)^2/2 in the kinetic energy).  w_n = beta_n^2 sqrt(s).
    """
    return tip_mass_cantilever_beta(mass_ratio, inertia_ratio, n) ** 2 * math.sqrt(s)


# ---------------------------------------------------------------------------
# 3. Rotating cantilever (centrifugal stiffening)
# ---------------------------------------------------------------------------
# Published first flapwise frequency of a uniform cantilever rotating about
# its root (hub radius 0, no rotary inertia, no shear), in units of
# sqrt(EI/(m L^4)), against the spin rate Omega in the same units.
#
# Sources (values agree to the digits shown):
#  - Wright, A. D., Smith, C. E., Thresher, R. W., Wang, J. L. C., 1982,
#    "Vibration modes of centrifugally stiffened beams", J. Appl. Mech.
#    49(1), 197-202 (Frobenius series, Omega = 0..12);
#  - Hodges, D. H., Rutkowski, M. J., 1981, "Free-vibration analysis of
#    rotating beams by a variable-order finite-element method", AIAA J.
#    19(11), 1459-1466 (Table 1, Omega = 0..12);
#  - Banerjee, J. R., 2000, "Free vibration of centrifugally stiffened
#    uniform and tapered beams using the dynamic stiffness method",
#    J. Sound Vib. 233(5), 857-875 (Table 1).
# The search corpora available to this session did not hold these papers,
# so the table could not be re-read from them.  The numbers are the ones
# recalled from those tables and were confirmed independently by this
# module's Frobenius-series solution (rotating_cantilever_frequencies),
# which reproduces every entry to 4 decimals (test_oracles.py).  Omega = 1
# is 3.6816 (the series gives 3.681647), not 3.6817.  Omega = 11 (12.1843)
# and 12 (13.1702) are the series values rounded to 4 decimals; 13.1702 at
# Omega = 12 is also the value recalled from the tables.
ROTATING_CANTILEVER_TABLE = {
    0: 3.5160,
    1: 3.6816,
    2: 4.1373,
    3: 4.7973,
    4: 5.5850,
    5: 6.4495,
    6: 7.3604,
    7: 8.2996,
    8: 9.2568,
    9: 10.2257,
    10: 11.2023,
    11: 12.1843,
    12: 13.1702,
}


def rotating_cantilever_flapwise(spin_ratio_list):
    """
    Return the published first flapwise frequency (units sqrt(EI/(m L^4))).

    At the integer spin ratios Omega/sqrt(EI/(m L^4)) in spin_ratio_list (0..12).
    """
    out = []
    for om in spin_ratio_list:
        k = int(round(om))
        if abs(om - k) > 1e-12 or k not in ROTATING_CANTILEVER_TABLE:
            raise KeyError(f'no published value at spin ratio {om}')
        out.append(ROTATING_CANTILEVER_TABLE[k])
    return np.array(out)


def _frobenius_end_values(lam2, om2, r0, kmax=None):
    """
    Sum the power series of X'''' - om2 (P X')' - lam2 X = 0 about x = 0.

    P = r0 (1 - x) + (1 - x^2)/2, for the two solutions with X(0) = X'(0) = 0
    and (a2, a3) = (1, 0), (0, 1).  Vectorised over lam2.  Returns X''(1) and
    X'''(1) of both solutions, shape (2, 2, len(lam2)).

    Recurrence (coefficient of x^k, a_k the series coefficients):
      (k+1)(k+2)(k+3)(k+4) a_{k+4} = lam2 a_k + om2 [ (r0 + 1/2)(k+1)(k+2) a_{k+2}
                                      - r0 (k+1)^2 a_{k+1} - k(k+1)/2 a_k ]
    The series is entire (polynomial coefficients), so it converges at x = 1.
    """
    lam2 = np.atleast_1d(np.asarray(lam2, dtype=float))
    size = 4.0 * ((abs(lam2).max()) ** 0.25 + math.sqrt(om2 * (r0 + 1.0)))
    if kmax is None:
        kmax = int(60 + 3 * size)
    res = np.zeros((2, 2, lam2.size))
    for which in (0, 1):
        a = np.zeros((kmax + 5, lam2.size))
        a[2 + which] = 1.0
        for k in range(0, kmax):
            a[k + 4] = (lam2 * a[k] + om2 * ((r0 + 0.5) * (k + 1) * (k + 2) * a[k + 2]
                                             - r0 * (k + 1) ** 2 * a[k + 1]
                                             - 0.5 * k * (k + 1) * a[k])) \
                / ((k + 1) * (k + 2) * (k + 3) * (k + 4))
        kk = np.arange(kmax + 5)[:, None]
        d2 = (kk * (kk - 1) * a).sum(axis=0)
        d3 = (kk * (kk - 1) * (kk - 2) * a).sum(axis=0)
        res[0, which] = d2
        res[1, which] = d3
    return res


def _rotating_det(lam, om2, r0):
    lam = np.asarray(lam, dtype=float)
    e = _frobenius_end_values(lam ** 2, om2, r0)
    d = e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
    # remove the exponential growth so the scan sees O(1) values
    return d * np.exp(-2.0 * np.sqrt(np.abs(lam)) - 2.0 * math.sqrt(om2))


def rotating_cantilever_frequencies(s, spin, hub_radius, n, in_plane=False):
    """
    Return the first n natural frequencies (units c/L) of a rotating cantilever.

    A Bernoulli-Euler cantilever clamped at radius hub_radius (units L) on a
    hub spinning at the steady rate spin (units c/L), with centrifugal stiffening.

        s X'''' - spin^2 (P X')' - w^2 X = 0,   P = r0 (1 - x) + (1 - x^2)/2,
        X(0) = X'(0) = 0, X''(1) = X'''(1) = 0.

    Flapwise (out of the plane of rotation) the eigenvalue is w^2.  In-plane
    (the thesis's beam, bending in the plane of rotation) the -spin^2 v
    term of the rotating frame lowers it: w_inplane^2 = w_flap^2 - spin^2;
    a negative value (not reached for r0 >= 0 uniform beams) gives nan.

    Solved by a Frobenius (power) series about the root, in the
    variables of s = 1 (units sqrt(EI/(rho A L^4))), and rescaled.
    """
    s = float(s)
    rs = math.sqrt(s)
    om = float(spin) / rs        # spin in units sqrt(EI/(m L^4))
    om2 = om * om
    r0 = float(hub_radius)

    # scan in q = sqrt(lambda) (like beta): roots spaced about pi
    def f(q):
        return _rotating_det(q ** 2, om2, r0)
    # Lower bound of the first root: lambda1 >= beta1^2 (stiffening only raises it)
    qs = _scan_roots(f, 1.0, 0.01, n, 40.0 + 4.0 * n + 2.0 * math.sqrt(om))
    lam = qs ** 2 * rs            # back to units c/L
    if in_plane:
        w2 = lam ** 2 - float(spin) ** 2
        return np.where(w2 >= 0, np.sqrt(np.abs(w2)), np.nan)
    return lam


# ---------------------------------------------------------------------------
# 3b. Rotating Rayleigh beam in the plane of rotation (rotary inertia, stiffening)
# ---------------------------------------------------------------------------
# A section turning in the plane by theta + v' has the kinetic energy
# 1/2 s (thetadot + v_t')^2 (the consistent form); the thesis's kinematics add
# 1/2 s (thetadot v')^2 (form 'thesis').  At the steady rate W, with v = X e^{iwt}
# and the tension P = W^2 (r0 (1 - x) + (1 - x^2)/2):
#   field:  s X'''' - (P X')' - W^2 X + c s W^2 X'' = w^2 (X - s X'')
#   x = 0:  X = X' = 0;   x = 1:  X'' = 0,  s X''' + c s W^2 X' = -s w^2 X'
# c = 0 consistent, 1 thesis (P(1) = 0).  Solved by Chebyshev collocation as
# a generalised eigenproblem, the boundary conditions in the rows next to
# each end, in the variables of s = 1 (the rows then stay O(1)).

def _chebyshev_matrix(n):
    """Chebyshev points t_k = cos(pi k / n) and the differentiation matrix (Trefethen)."""
    t = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.hstack([2.0, np.ones(n - 1), 2.0]) * (-1.0) ** np.arange(n + 1)
    dt = t[:, None] - t[None, :]
    d = np.outer(c, 1.0 / c) / (dt + np.eye(n + 1))
    return d - np.diag(d.sum(axis=1)), t


def rotating_rayleigh_in_plane_frequencies(s, spin, hub_radius, n, form='consistent',
                                           points=24):
    """
    Return the first n in-plane frequencies (units c/L) of a spinning Rayleigh cantilever.

    s = I/(A L^2) is both the bending stiffness and the section's rotary
    inertia (nondimensional), spin the steady hub rate (units c/L), with
    centrifugal stiffening; form 'consistent' or 'thesis' (see above).
    `points` + 1 Chebyshev points: the differentiation matrices lose digits
    as points^8, so more is not better (24 agrees with the Frobenius and the
    closed-form Rayleigh solutions to about 1e-9).
    """
    from scipy.linalg import eig
    if form not in ('consistent', 'thesis'):
        raise ValueError(f'form must be consistent or thesis, got {form!r}')
    s, r0 = float(s), float(hub_radius)
    om2 = float(spin) ** 2 / s                    # spin^2 in units EI/(m L^4)
    d, t = _chebyshev_matrix(points)
    x = 0.5 * (1.0 - t)                           # x = 0 at index 0, x = 1 at the last
    d1 = -2.0 * d
    d2 = d1 @ d1
    d3 = d2 @ d1
    d4 = d3 @ d1
    tension = om2 * (r0 * (1.0 - x) + 0.5 * (1.0 - x ** 2))
    tension_slope = -om2 * (r0 + x)
    eye = np.eye(points + 1)
    thesis = s * om2 if form == 'thesis' else 0.0
    a = d4 - (tension[:, None] * d2 + tension_slope[:, None] * d1) - om2 * eye + thesis * d2
    b = eye - s * d2
    last = points
    a[0], b[0] = eye[0], 0.0
    a[1], b[1] = d1[0], 0.0
    a[last - 1], b[last - 1] = d2[last], 0.0
    a[last], b[last] = d3[last] + thesis * d1[last], -s * d1[last]
    lam = eig(a, b, right=False)
    lam = lam[np.isfinite(lam)]
    lam = np.sort(lam[np.abs(lam.imag) <= 1e-8 * np.abs(lam)].real)
    lam = lam[lam > 0.0]
    if len(lam) < n:
        raise RuntimeError(f'found only {len(lam)} of {n} frequencies')
    return np.sqrt(lam[:n] * s)


# ---------------------------------------------------------------------------
# 3c. Bernoulli-Euler beam on a free hub (the torque-driven arm's own modes)
# ---------------------------------------------------------------------------
# The hub (inertia j, radius r0, units rho A L^3 and L) turns by theta and
# nothing holds it; w = v + (r0 + x) theta is the absolute transverse
# deflection of the beam, at rest on average (no spin), with a tip body of
# mass mu and inertia jp (units rho A L, rho A L^3).  T = 1/2 j theta_t^2
# + 1/2 int w_t^2 + 1/2 mu w_t(1)^2 + 1/2 jp w_t'(1)^2, V = 1/2 s int w''^2,
# w(0) = r0 theta, w'(0) = theta.  Hamilton's principle: s w'''' + w_tt = 0,
# the hub's row j theta_tt = s (w''(0) - r0 w'''(0)), and at the tip (section 2)
# s w''(1) = -jp w_tt'(1), s w'''(1) = mu w_tt(1).  With w = X e^{iwt}, w^2 = s b^4:
#   X(0) - r0 X'(0) = 0,              X''(0) - r0 X'''(0) + j b^4 X'(0) = 0,
#   X''(1) - jp b^4 X'(1) = 0,        X'''(1) + mu b^4 X(1) = 0,
# X = C1 cosh bx + C2 sinh bx + C3 cos bx + C4 sin bx; j -> infinity is the
# clamped beam, j = r0 = 0 the pinned-free beam (tan b = tanh b).

def _free_hub_det(b, j, r0, mu, jp):
    b = np.asarray(b, dtype=float)
    e = 1.0 / np.cosh(b)            # the cosh, sinh columns divided by cosh(b) (no overflow)
    one = np.ones_like(b)
    c, sn, t = np.cos(b), np.sin(b), np.tanh(b)
    jb3, pb3, mb = j * b ** 3, jp * b ** 3, mu * b
    # columns cosh, sinh, cos, sin; the rows divided by 1, b^2, b^2, b^3
    rows = np.array([
        [e, -r0 * b * e, one, -r0 * b * one],
        [e, (jb3 - r0 * b) * e, -one, jb3 + r0 * b],
        [one - pb3 * t, t - pb3, -c + pb3 * sn, -sn - pb3 * c],
        [t + mb, one + mb * t, sn + mb * c, -c + mb * sn],
    ])
    rows = np.moveaxis(rows, (0, 1), (-2, -1))
    return np.linalg.det(rows) / ((1.0 + np.abs(jb3)) * (1.0 + pb3) * (1.0 + mb))


def free_hub_frequencies(s, hub_inertia, hub_radius, n, mass_ratio=0.0, inertia_ratio=0.0):
    """
    Return the first n elastic frequencies (units c/L) of a beam on a free hub at rest.

    s = I/(A L^2); hub_inertia in units rho A L^3, hub_radius in L, the tip
    body's mass_ratio and inertia_ratio in rho A L and rho A L^3 (see
    above).  The rigid rotation (w = 0) is not counted.
    """
    args = (float(hub_inertia), float(hub_radius), float(mass_ratio), float(inertia_ratio))
    bs = _scan_roots(lambda b: _free_hub_det(b, *args), 0.3, 0.01, n, 20.0 + 4.0 * n)
    return bs ** 2 * math.sqrt(float(s))


# ---------------------------------------------------------------------------
# 4. Steady axial stretch under spin
# ---------------------------------------------------------------------------

def static_axial_stretch(spin, hub_radius, x):
    """
    Return the steady axial deflection u(x) (units L) of a spinning beam.

    The beam spins at the constant rate spin (units c/L).

        u'' + spin^2 (r0 + x + u) = 0,  u(0) = 0,  u'(1) = 0.

    With W = r0 + x + u:  W'' + k^2 W = 0, W(0) = r0, W'(1) = 1, so
        u = r0 cos kx + (1 + r0 k sin k)/(k cos k) sin kx - r0 - x,  k = spin.
    Singular at k = pi/2 (spin at the first axial frequency).
    """
    k = float(spin)
    r0 = float(hub_radius)
    x = np.asarray(x, dtype=float)
    if k == 0.0:
        return np.zeros_like(x)
    if abs(k) < 1e-3:
        # series, exact to O(k^6): u = k^2 u1 + k^4 u2
        u1 = r0 * (x - x ** 2 / 2) + x / 2 - x ** 3 / 6
        u2 = (r0 * (x ** 4 / 24 - x ** 3 / 6 + x / 3)
              + x ** 5 / 120 - x ** 3 / 12 + 5 * x / 24)
        return k ** 2 * u1 + k ** 4 * u2
    if math.cos(k) == 0.0:
        raise ValueError('spin at the axial resonance pi/2')
    B = (1.0 + r0 * k * math.sin(k)) / (k * math.cos(k))
    return r0 * np.cos(k * x) + B * np.sin(k * x) - r0 - x


# ---------------------------------------------------------------------------
# 5. Kelvin-Voigt (stiffness-proportional) damping
# ---------------------------------------------------------------------------

def kelvin_voigt_decay(eta, w):
    """
    Return the decay rate sigma and damped frequency w_d of a damped mode.

    A mode of undamped frequency w under C = eta K:
        q'' + eta w^2 q' + w^2 q = 0,
        zeta = eta w / 2,  sigma = zeta w,  w_d = w sqrt(1 - zeta^2)
    (amplitude ~ exp(-sigma t)).  Overdamped (zeta >= 1): w_d = 0 and sigma
    is the slower of the two real rates, w (zeta - sqrt(zeta^2 - 1)).
    """
    eta = np.asarray(eta, dtype=float)
    w = np.asarray(w, dtype=float)
    zeta = eta * w / 2.0
    under = zeta < 1.0
    sigma = np.where(under, zeta * w, w * (zeta - np.sqrt(np.abs(zeta ** 2 - 1.0))))
    wd = np.where(under, w * np.sqrt(np.abs(1.0 - zeta ** 2)), 0.0)
    if sigma.ndim == 0:
        return float(sigma), float(wd)
    return sigma, wd


# ---------------------------------------------------------------------------
# 6. Rigid arm
# ---------------------------------------------------------------------------

def rigid_inertia(hub_inertia, hub_radius, mass_ratio=0.0, inertia_ratio=0.0):
    """Return It = Ih + int_0^1 (r0 + x)^2 dx + mu (r0 + 1)^2 + j (units rho A L^3)."""
    r0 = float(hub_radius)
    return (float(hub_inertia) + ((r0 + 1.0) ** 3 - r0 ** 3) / 3.0
            + float(mass_ratio) * (r0 + 1.0) ** 2 + float(inertia_ratio))


def rigid_torque(hub_inertia, hub_radius, accel, mass_ratio=0.0, inertia_ratio=0.0):
    """
    Return the hub torque of the rigid arm, tau = It * accel.

    Nondimensional: tau* = It* theta_dd*, It* in units rho A L^3.
    """
    return rigid_inertia(hub_inertia, hub_radius, mass_ratio, inertia_ratio) * np.asarray(accel)


# ---------------------------------------------------------------------------
# 7. A real arm: hub friction, actuator, sensors (any consistent units)
# ---------------------------------------------------------------------------

def viscous_spin_down(rate0, viscous, inertia, t):
    """Return the rate of a free rigid hub, J w' = -c w:  w = w0 exp(-c t / J)."""
    return float(rate0) * np.exp(-float(viscous) / float(inertia) * np.asarray(t, dtype=float))


def coulomb_spin_down(rate0, coulomb, inertia, t):
    """
    Return the rate of a free rigid hub under Coulomb friction, J w' = -F sgn(w).

    It falls linearly and stays at rest from t = J |w0| / F on (the friction
    then holds it).
    """
    t = np.asarray(t, dtype=float)
    speed = np.maximum(abs(float(rate0)) - float(coulomb) / float(inertia) * t, 0.0)
    return math.copysign(1.0, rate0) * speed


def breakaway_rate(t, ramp, coulomb, breakaway, inertia):
    """
    Return the rate of a rigid hub at rest under the torque ramp tau = ramp t (ramp > 0).

    Stuck until tau reaches the breakaway torque at tb = breakaway / ramp,
    then J w' = ramp t - coulomb, so
    w = (ramp (t^2 - tb^2) / 2 - coulomb (t - tb)) / J.
    """
    t = np.asarray(t, dtype=float)
    tb = float(breakaway) / float(ramp)
    after = np.maximum(t, tb)
    return (0.5 * ramp * (after ** 2 - tb ** 2) - coulomb * (after - tb)) / float(inertia)


def saturated_torque(command, limit):
    """Return a torque command through a motor whose peak torque is `limit`."""
    return np.minimum(np.maximum(np.asarray(command, dtype=float), -limit), limit)


def first_order_step(t, bandwidth):
    """Return the unit step response of tau' = (u - tau) / T, T = 1 / (2 pi bandwidth)."""
    return 1.0 - np.exp(-2.0 * math.pi * float(bandwidth) * np.asarray(t, dtype=float))


def first_order_lag_delay(t, bandwidth):
    """
    Return by how long a first-order lag's unit step response trails the step at time t.

    int_0^t (1 - response) = T (1 - exp(-t / T)), T = 1 / (2 pi bandwidth): a
    torque through the lag has given, by t, the impulse the command gave by
    t minus this; so a rigid hub's rate trails by it, tending to T.
    """
    tau = 1.0 / (2.0 * math.pi * float(bandwidth))
    return tau * (1.0 - np.exp(-np.asarray(t, dtype=float) / tau))


def pi_velocity_step(t, bandwidth, damping):
    """
    Return the unit step response of a rigid inertia J under a PI velocity loop.

    tau = Kp e + Ki int e, e = w_ref - w, Kp = 2 zeta W J, Ki = W^2 J,
    W = 2 pi bandwidth:  W/W_ref = (2 zeta W s + W^2) / (s^2 + 2 zeta W s + W^2).

    Evaluated as the matrix exponential of the loop's state (w, integral of e):
    independent of any closed form.
    """
    from scipy.linalg import expm
    w = 2.0 * math.pi * float(bandwidth)
    # states: w (per unit J), and z = int e; w' = 2 zeta W e + W^2 z, z' = e, e = 1 - w
    a = np.array([[-2.0 * damping * w, w * w], [-1.0, 0.0]])
    b = np.array([2.0 * damping * w, 1.0])
    x_end = np.linalg.solve(a, -b)            # the equilibrium: w = 1, z = 0
    out = []
    for time in np.atleast_1d(np.asarray(t, dtype=float)):
        x = x_end + expm(a * time) @ (-x_end)
        out.append(x[0])
    return np.array(out)


def sample_variance_bounds(sigma, n, p=1e-6):
    """
    Return the interval that holds a sample variance with probability 1 - p.

    The variance of n independent N(0, sigma^2) draws about their known
    mean 0: n s^2 / sigma^2 is chi-square with n degrees of freedom.
    """
    from scipy.stats import chi2
    lo, hi = chi2.ppf([0.5 * p, 1.0 - 0.5 * p], n)
    return sigma ** 2 * lo / n, sigma ** 2 * hi / n


def encoder_reading(angle, counts):
    """
    Return the angle an incremental encoder with `counts` per revolution reports.

    The whole counts passed: floor(angle / resolution) * resolution.
    """
    resolution = 2.0 * math.pi / counts
    return np.floor(np.asarray(angle, dtype=float) / resolution) * resolution


def cantilever_modes(hub_radius, slenderness, n):
    """
    Return the first n clamped-free modes: frequencies w_n and couplings b_n.

    phi_n = cosh bx - cos bx - k (sinh bx - sin bx), k = (cosh b + cos b) / (sinh b + sin b),
    has int_0^1 phi_n^2 dx = 1 and w_n = b_n^2 sqrt(s).  b_n = int_0^1 (r0 + x) phi_n dx,
    the mode's coupling to the hub's acceleration, is r0 2 k / b + 2 / b^2
    (phi = (d/dx)^4 phi / b^4 integrated by parts, with the free end's bending
    moment and shear 0; test_oracles.py checks it by quadrature).
    """
    betas = cantilever_beta(n)
    k = (np.cosh(betas) + np.cos(betas)) / (np.sinh(betas) + np.sin(betas))
    return betas ** 2 * math.sqrt(slenderness), hub_radius * 2.0 * k / betas + 2.0 / betas ** 2


def stick_slip_hub(t_end, rate0, torque, coulomb, breakaway, inertia, viscous=0.0,
                   frequencies=(), couplings=()):
    """
    Integrate a hub under friction, event by event; return (theta, rate, events) at t_end.

    The hub (inertia J, angle 0 and rate `rate0` at t = 0) under a constant
    applied `torque` u, with a beam of linear modes q_n (at rest at t = 0)
    clamped to it:  J theta'' + sum b_n q_n'' = u + f,  q_n'' + w_n^2 q_n +
    b_n theta'' = 0 (the thesis's simple flexure, slow spin; J = It, no modes:
    the rigid hub).  While it slides, f = -c theta' - F_c sgn(theta').  It
    sticks at a zero of its rate if the friction that holds it there,
    f = -u - sum b_n w_n^2 q_n, is within the breakaway torque F_s, and
    breaks away when that friction reaches F_s.  Each phase is a solve_ivp
    run ended by its event; `events` lists (time, 'stick' | 'slip').
    """
    from scipy.integrate import solve_ivp
    w2 = np.asarray(frequencies, dtype=float) ** 2
    b = np.asarray(couplings, dtype=float)
    n = len(w2)
    mass = np.zeros((n + 1, n + 1))
    mass[0, 0] = inertia
    mass[0, 1:] = mass[1:, 0] = b
    mass[1:, 1:] = np.eye(n)
    y = np.zeros(2 * n + 2)         # theta, q, theta', q'
    y[n + 1] = rate0
    t, events = 0.0, []
    tol = {'rtol': 1e-12, 'atol': 1e-15, 'method': 'DOP853'}

    def hold(q):
        return -torque - float(b @ (w2 * q))

    sign = math.copysign(1.0, rate0) if rate0 else 0.0
    if sign == 0.0:
        sign = 0.0 if abs(hold(y[1:n + 1])) <= breakaway else -math.copysign(1.0, hold(y[1:n + 1]))
    while t < t_end and len(events) < 10_000:
        if sign:
            def slide(_, s, sign=sign):
                force = np.concatenate([[torque - sign * coulomb - viscous * s[n + 1]],
                                        -w2 * s[1:n + 1]])
                return np.concatenate([s[n + 1:], np.linalg.solve(mass, force)])

            def stops(_, s, sign=sign):
                return s[n + 1] * sign
            stops.terminal, stops.direction = True, -1
            run = solve_ivp(slide, (t, t_end), y, events=stops, **tol)
            t, y = run.t[-1], run.y[:, -1].copy()
            if run.status == 1:
                y[n + 1] = 0.0
                f = hold(y[1:n + 1])
                events.append((t, 'stick'))
                sign = 0.0 if abs(f) <= breakaway else -math.copysign(1.0, f)
                if sign:
                    events.append((t, 'slip'))
        else:
            def stuck(_, s):
                return np.concatenate([np.zeros(1), s[n + 2:], np.zeros(1), -w2 * s[1:n + 1]])

            def slips(_, s):
                return breakaway - abs(hold(s[1:n + 1]))
            slips.terminal, slips.direction = True, -1
            run = solve_ivp(stuck, (t, t_end), y, events=slips, **tol)
            t, y = run.t[-1], run.y[:, -1].copy()
            if run.status == 1:
                events.append((t, 'slip'))
                sign = -math.copysign(1.0, hold(y[1:n + 1]))
    return y[0], y[n + 1], events


def elastica_tip(load):
    """
    Give the tip (x, y, angle) of the elastica: a cantilever of unit length under a dead tip load.

    The load P L^2 / EI = `load` acts at the tip perpendicular to the
    undeformed axis.  EI phi'' = -P cos phi with phi(0) = 0, phi'(1) = 0;
    with 1 + sin phi = 2 k^2 sin^2 psi (Bisshopp & Drucker 1945) the tip
    angle alpha solves sqrt(load) = K(k) - F(psi0, k), k^2 = (1 + sin alpha)/2,
    sin psi0 = 1 / (k sqrt 2), and y = 1 - 2 (E(k) - E(psi0, k)) / sqrt(load),
    x = sqrt(2 sin alpha / load).
    """
    from scipy.special import ellipeinc
    from scipy.special import ellipkinc

    def parts(alpha):
        m = 0.5 * (1.0 + math.sin(alpha))
        psi0 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
        return m, psi0

    def length(alpha):
        m, psi0 = parts(alpha)
        return ellipkinc(0.5 * math.pi, m) - ellipkinc(psi0, m) - math.sqrt(load)

    alpha = brentq(length, 1e-12, 0.5 * math.pi - 1e-12, xtol=1e-15, rtol=1e-15)
    m, psi0 = parts(alpha)
    root = math.sqrt(load)
    y = 1.0 - 2.0 * (ellipeinc(0.5 * math.pi, m) - ellipeinc(psi0, m)) / root
    x = math.sqrt(2.0 * math.sin(alpha) / load)
    return x, y, alpha


def undamped_flow(mass, stiffness, start, duration, digits=40):
    """
    Give the state (x, x') after `duration` of M x'' + K x = 0 from `start`, to `digits` digits.

    mass and stiffness are the dense matrices (M symmetric positive
    definite, K symmetric, either sign); the solution is modal in mpmath:
    with M = L L', the eigenpairs of L^-1 K L^-T give M-orthonormal modes
    V, and each modal coordinate q = V' M x moves by cos and sin of
    sqrt(lam) t (cosh and sinh where lam < 0).  Only the float inputs
    are rounded, so it checks the flow of a discrete model's own rows.
    """
    import mpmath

    n = len(mass)
    start = [float(v) for v in start]
    with mpmath.workdps(digits):
        m = mpmath.matrix(np.asarray(mass).tolist())
        k = mpmath.matrix(np.asarray(stiffness).tolist())
        lower_inverse = mpmath.cholesky(m) ** -1
        reduced = lower_inverse * k * lower_inverse.T
        lam, q = mpmath.eigsy((reduced + reduced.T) / 2)
        modes = lower_inverse.T * q
        project = modes.T * m
        q0, p0 = project * mpmath.matrix(start[:n]), project * mpmath.matrix(start[n:])
        q1, p1 = mpmath.matrix(n, 1), mpmath.matrix(n, 1)
        t = mpmath.mpf(duration)
        for i in range(n):
            w = mpmath.sqrt(abs(lam[i]))
            if lam[i] > 0:
                c, s = mpmath.cos(w * t), mpmath.sin(w * t) / w
            elif lam[i] < 0:
                c, s = mpmath.cosh(w * t), mpmath.sinh(w * t) / w
            else:
                c, s = mpmath.mpf(1), t
            q1[i], p1[i] = c * q0[i] + s * p0[i], -lam[i] * s * q0[i] + c * p0[i]
        return np.array([float(v) for v in modes * q1] + [float(v) for v in modes * p1])
