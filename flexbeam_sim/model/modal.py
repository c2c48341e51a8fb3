"""
The exact modal solution of the simple-flexure model (thesis chapters 3-4, Appendix B).

With v(x,t) = sum_n q_n(t) Phi_n(x) over the clamped-free cantilever modes,
each modal coordinate obeys

    q_n'' + (w_n^2 - thetadot^2) q_n = -a_n thetaddot,

where w_n = beta_n^2 sqrt(I*) and a_n = int (r0*+x) Phi_n dx.  Everything
here is nondimensional (x in units of L, time in units of L/c).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.model.params import NondimensionalBeam
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


def cantilever_roots(n_modes: int) -> np.ndarray:
    """
    Return the first n roots beta_n of cosh(beta) cos(beta) = -1.

    cos(b) + 1/cosh(b) has the same roots and stays O(1), so the root
    finder keeps full precision for high modes where cosh overflows.
    """
    def f(b):
        return math.cos(b) + 1.0 / math.cosh(b) if b < 700.0 else math.cos(b)

    return np.array([brentq(f, (n - 1) * math.pi + 1e-9, n * math.pi, xtol=1e-15, rtol=1e-15)
                     for n in range(1, n_modes + 1)])


def _mode_parts(beta):
    """
    Return e_n and the decaying-exponential factors of Phi_n.

    They are evaluated without cancelling cosh against sinh:

    Phi(x) = gp e^{beta(x-1)} + gm e^{-beta x} - cos(beta x) + e sin(beta x),
    with gp = (1-e) e^{beta}/2 and gm = (1+e)/2.
    """
    beta = np.asarray(beta, dtype=float)
    em = np.exp(-beta)
    sb, cb = np.sin(beta), np.cos(beta)
    denom = 1.0 - em * em + 2.0 * em * sb          # 2 e^{-beta} (sinh + sin)
    e = (1.0 + em * em + 2.0 * em * cb) / denom    # (cosh + cos)/(sinh + sin)
    gp = (sb - cb - em) / denom                    # (1-e) e^{beta} / 2
    gm = 0.5 * (1.0 + e)
    return e, gp, gm


def mode_shape(beta, x, derivative: int = 0) -> np.ndarray:
    """
    Return Phi_n(x) or its derivative (0..3) for roots beta (shape (n,)) at points x.

    Returns an array of shape (n, len(x)); int_0^1 Phi_n^2 dx = 1.
    """
    beta = np.atleast_1d(np.asarray(beta, dtype=float))[:, None]
    x = np.atleast_1d(np.asarray(x, dtype=float))[None, :]
    e, gp, gm = (p for p in _mode_parts(beta))
    bx = beta * x
    grow = np.exp(beta * (x - 1.0))
    decay = np.exp(-bx)
    # d^k/dx^k of the four terms; trig derivatives cycle with period 4.
    k = derivative
    if k not in (0, 1, 2, 3):
        raise ValueError(f'derivative must be 0..3, got {derivative}')
    trig_cos = [np.cos(bx), -np.sin(bx), -np.cos(bx), np.sin(bx)][k]
    trig_sin = [np.sin(bx), np.cos(bx), -np.sin(bx), -np.cos(bx)][k]
    return beta ** k * (gp * grow + (-1.0) ** k * gm * decay - trig_cos + e * trig_sin)


@dataclass(frozen=True)
class ModalBeam:
    """Modal data of the simple-flexure beam: roots, frequencies, load factors."""

    beam: NondimensionalBeam
    beta: np.ndarray        # cantilever roots
    frequency: np.ndarray   # w_n = beta_n^2 sqrt(I*)
    load: np.ndarray        # a_n = int (r0*+x) Phi_n dx
    tip: np.ndarray         # Phi_n(1) = +-2

    @classmethod
    def build(cls, beam: NondimensionalBeam, n_modes: int) -> 'ModalBeam':
        if n_modes < 1:
            raise ValueError(f'n_modes must be at least 1, got {n_modes}')
        beta = cantilever_roots(n_modes)
        e, _, _ = _mode_parts(beta)
        frequency = beta ** 2 * math.sqrt(beam.slenderness)
        load = 2.0 * (1.0 + beam.hub_radius * beta * e) / beta ** 2
        tip = mode_shape(beta, [1.0])[:, 0]
        return cls(beam, beta, frequency, load, tip)

    def shapes(self, x, derivative: int = 0) -> np.ndarray:
        return mode_shape(self.beta, x, derivative)

    def body_force_series(self, x) -> np.ndarray:
        """sum_n a_n Phi_n(x): the modal expansion of r0*+x (thesis Plot 4)."""
        return self.load @ self.shapes(x)


@dataclass(frozen=True)
class ModalResponse:
    """Modal coordinates q_n(t) and their rates at the times t."""

    modes: ModalBeam
    t: np.ndarray
    q: np.ndarray       # shape (n_modes, len(t))
    q_dot: np.ndarray

    def deflection(self, x) -> np.ndarray:
        """v(x, t), shape (len(x), len(t))."""
        return self.modes.shapes(x).T @ self.q

    @property
    def tip_deflection(self) -> np.ndarray:
        return self.modes.tip @ self.q

    def residual_amplitude(self) -> np.ndarray:
        """
        Return the amplitude of each mode's free vibration at the last time.

        The amplitude is sqrt(q^2 + (q_dot/w)^2), valid once the hub is at rest.
        """
        w = self.modes.frequency
        return np.hypot(self.q[:, -1], self.q_dot[:, -1] / w)


def cancelling_final_time(frequency: float, angle: float, k: int) -> float:
    """
    Return the pulse length te that leaves a mode of frequency w at rest.

    A rectangular velocity pulse through `angle` leaves no residual vibration
    in that mode when kappa te = 2 k pi with kappa^2 = w^2 - (angle/te)^2,
    hence te = sqrt(4 k^2 pi^2 + angle^2) / w (thesis eq. 4.15).
    """
    if k < 1:
        raise ValueError(f'k must be a positive integer, got {k}')
    if not angle > 0.0:
        raise ValueError(f'angle must be positive, got {angle}')
    return math.sqrt(4.0 * k * k * math.pi ** 2 + angle * angle) / frequency


def pulse_response(modes: ModalBeam, rate: float, final_time: float, t) -> ModalResponse:
    """
    Return the closed-form response to a rectangular velocity pulse.

    The hub turns at thetadot = rate for 0 < t < te (te = final_time), zero
    after, with the beam at rest at t = 0 (thesis chapter 4).
    """
    t = np.asarray(t, dtype=float)
    w = modes.frequency[:, None]
    a = modes.load[:, None]
    kappa2 = modes.frequency ** 2 - rate ** 2
    if np.any(kappa2 <= 0.0):
        raise ValueError(
            f'pulse rate {rate:g} is at or above the first natural frequency '
            f'{modes.frequency[0]:g}: the spinning beam has no bounded modal solution')
    kappa = np.sqrt(kappa2)[:, None]
    te = final_time
    during = (t > 0.0) & (t <= te)
    after = t > te
    q = np.zeros((len(modes.beta), len(t)))
    q_dot = np.zeros_like(q)
    q[:, during] = -a * rate * np.sin(kappa * t[during]) / kappa
    q_dot[:, during] = -a * rate * np.cos(kappa * t[during])
    q_end = -a * rate * np.sin(kappa * te) / kappa
    q_dot_end = -a * rate * np.cos(kappa * te) + a * rate   # stop impulse adds a_n rate
    s = t[after] - te
    q[:, after] = q_end * np.cos(w * s) + q_dot_end / w * np.sin(w * s)
    q_dot[:, after] = -q_end * w * np.sin(w * s) + q_dot_end * np.cos(w * s)
    return ModalResponse(modes, t, q, q_dot)


def pulse_residual_amplitude(modes: ModalBeam, rate: float, final_time: float) -> np.ndarray:
    """Residual amplitude of each mode after a rectangular pulse, closed form."""
    return pulse_response(modes, rate, final_time, [final_time * 1.5]).residual_amplitude()


def integrate(modes: ModalBeam, profile, t, rtol: float = 1e-10) -> ModalResponse:
    """
    Return the modal response to any hub profile (see maneuvers.py).

    Between the profile's breakpoints the modal equations are integrated
    exactly (harmonic propagation) where the rate is steady, numerically
    (DOP853) where it varies smoothly; each jump applies the impulse
    q_n' += -a_n * jump.
    """
    t = np.asarray(t, dtype=float)
    if np.any(np.diff(t) < 0):
        raise ValueError('times must be sorted')
    n = len(modes.beta)
    a = modes.load
    jumps = sorted(j for j in profile.jumps() if j[1] != 0.0)
    breaks = profile.breakpoints()
    start_time = min([0.0] + list(breaks) + [float(t[0])])
    edges = sorted({start_time, float(t[-1])} | {b for b in breaks if start_time < b < t[-1]})
    q = np.zeros((n, len(t)))
    q_dot = np.zeros_like(q)
    y = np.zeros(2 * n)
    jump_at = {}            # a staircase has thousands: looked up, not scanned
    for tj, dv in jumps:
        jump_at[tj] = jump_at.get(tj, []) + [dv]
    for seg, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        for dv in jump_at.get(lo, ()):
            y[n:] -= a * dv
        last = seg == len(edges) - 2
        # t is sorted: the samples of [lo, hi) ([lo, hi] for the last) are one slice
        inside = slice(np.searchsorted(t, lo, 'left'),
                       np.searchsorted(t, hi, 'right' if last else 'left'))
        if profile.steady(0.5 * (lo + hi)):
            rate = float(profile.velocity(0.5 * (lo + hi)))
            q[:, inside], q_dot[:, inside] = _harmonic(modes, rate, y, t[inside] - lo)
            qe, qde = _harmonic(modes, rate, y, np.array([hi - lo]))
            y = np.concatenate([qe[:, 0], qde[:, 0]])
        else:
            y = _integrate_smooth(modes, profile, lo, hi, y, t, inside, q, q_dot, rtol)
    for tj, dv in jumps:   # a jump at the very last time shows in the rates
        if tj == edges[-1] and len(edges) > 1:
            q_dot[:, -1] -= a * dv
    return ModalResponse(modes, t, q, q_dot)


def _harmonic(modes, rate, y, s):
    """Free motion at constant rate: q'' + (w^2 - rate^2) q = 0, from y = (q, q')."""
    n = len(modes.beta)
    kappa2 = (modes.frequency ** 2 - rate ** 2)[:, None]
    q0, qd0 = y[:n, None], y[n:, None]
    s = s[None, :]
    if np.all(kappa2 > 0):
        k = np.sqrt(kappa2)
        return (q0 * np.cos(k * s) + qd0 / k * np.sin(k * s),
                -q0 * k * np.sin(k * s) + qd0 * np.cos(k * s))
    # spinning faster than a mode's frequency: that mode grows exponentially
    g = np.where(kappa2 > 0, np.sqrt(np.abs(kappa2)), 1j * np.sqrt(np.abs(kappa2)))
    qs = q0 * np.cos(g * s) + qd0 / g * np.sin(g * s)
    qds = -q0 * g * np.sin(g * s) + qd0 * np.cos(g * s)
    return qs.real, qds.real


def _integrate_smooth(modes, profile, lo, hi, y, t, inside, q, q_dot, rtol):
    n = len(modes.beta)
    w2, a = modes.frequency ** 2, modes.load

    def rhs(time, state):
        rate = profile.velocity(time)
        return np.concatenate([state[n:], -(w2 - rate * rate) * state[:n]
                               - a * profile.acceleration(time)])

    ends_at_hi = len(t[inside]) > 0 and t[inside][-1] == hi
    t_eval = t[inside] if ends_at_hi else np.concatenate([t[inside], [hi]])
    sol = solve_ivp(rhs, (lo, hi), y, method='DOP853', t_eval=t_eval, rtol=rtol, atol=1e-16,
                    max_step=0.25 * 2.0 * math.pi / modes.frequency[-1])
    if not sol.success:
        raise RuntimeError(f'modal integration failed: {sol.message}')
    m = len(t[inside])
    q[:, inside], q_dot[:, inside] = sol.y[:n, :m], sol.y[n:, :m]
    return sol.y[:, -1].copy()
