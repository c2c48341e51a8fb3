"""
The cubic Hermite element model, stepped by the 2-stage Gauss-Legendre scheme.

Each node carries the deflection and the slope (and, with extension, the
axial displacement and its slope); cubic Hermite shape functions on each
element make the discrete Lagrangian

    T = 1/2 J(x) thetadot^2 + thetadot (b + A x).x' + 1/2 x'.M x'
    V = 1/2 x.K x,   J(x) = J0 + 2 c.x + x.G x,

with M the consistent mass (plus the slope mass of rotary inertia and the
tip body's mass and inertia on the end node's deflection and slope), K
the bending (and axial) stiffness, G = Ms - Kg the spin mass less the
geometric stiffness of centrifugal stiffening, b how the hub's turning
loads the beam, and, with extension, A (antisymmetric: the Coriolis
coupling of u and v) and c (the centrifugal pull on u).  Its equations:

    M x'' + (b + A x) theta'' + 2 thetadot A x' + (K - thetadot^2 G) x + C x'
        = thetadot^2 c
    J(x) theta'' + 2 thetadot (c + G x).x' + (b + A x).x'' = tau

C = eta K_bending is Kelvin-Voigt damping.  The frequencies converge as
h^4 (h the element length), all matrices are banded, the step costs O(N).

Drives.  With the hub angle prescribed the rate is held over each step
(the angle is linear between the given step ends, as a velocity command
or a sampled trajectory means); a rate change is an impulse at the step's
start, which keeps the beam's momentum M x' + thetadot (b + A x).  Over
the step the beam equation is linear with constant coefficients and the
Gauss scheme keeps its energy (the Jacobi integral) exactly, so the hub's
work equals the change of kinetic plus strain energy to rounding.  A
velocity jump inside a step is taken by splitting the step there
(`step_rates`); a curved stretch of a prescribed motion is taken with the
hub's rate and acceleration at the stage times (`_smooth_advance`).  With
the hub torque given the hub row borders the stage system (one more banded
solve); the shape-dependent hub inertia and the spin terms are taken at the
step's start.

Everything is nondimensional (thesis eq. 3.2).
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math
from typing import NamedTuple

from flexbeam_sim.model.banded import Banded
from flexbeam_sim.model.banded import csr_product
from flexbeam_sim.model.base import ArmModel
from flexbeam_sim.model.base import ArmState
from flexbeam_sim.model.base import BeamMotion
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.fd import check_hub
from flexbeam_sim.model.fd import lowest_free_hub_modes
from flexbeam_sim.model.fd import lowest_modes
from flexbeam_sim.model.gauss_legendre import A as STAGE_ROOT
from flexbeam_sim.model.gauss_legendre import band_layout
from flexbeam_sim.model.gauss_legendre import bandwidth
from flexbeam_sim.model.gauss_legendre import BUTCHER
from flexbeam_sim.model.gauss_legendre import ComplexBandedLU
from flexbeam_sim.model.gauss_legendre import NODES
from flexbeam_sim.model.gauss_legendre import phase_error_per_period
from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.gauss_legendre import stage_matrix
from flexbeam_sim.model.gauss_legendre import step_update
from flexbeam_sim.model.gauss_legendre import WEIGHTS
from flexbeam_sim.model.grid import Nodes
from flexbeam_sim.model.params import NondimensionalBeam
from flexbeam_sim.model.transition import Transition
import numpy as np
from scipy import sparse
from scipy.linalg import lapack

# Gauss points on [0, 1]: five are exact for every element integral here
# (degree <= 8: tension quadratic times two slopes quadratic)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)
_GAUSS_X, _GAUSS_W = 0.5 * (_GAUSS_X + 1.0), 0.5 * _GAUSS_W
# cached stage factors and held-step operators (per step length and rate): a held
# rate reuses its own
_CACHE_SIZE = 8
# fixed-point passes of a torque-driven step (coefficients at the step's middle)
TORQUE_PASSES = 2
# From this many elements on, a held step keeps the beam's state and the bending
# stiffness in extended precision: in double the stiffness's rounding, which
# grows as N^4 against the forces of the low modes, overtakes the grid's own
# error and the pulse error grows with N (docs/numerics.md, "Fine grids").
EXTENDED_FROM = 100
EXTENDED = np.longdouble
# the platform's long double carries more digits than double (x86-64: 64-bit
# mantissa); where it does not, the grid range is capped instead (sim/settings.py)
HAS_EXTENDED = bool(np.finfo(EXTENDED).eps < 0.5 * np.finfo(float).eps)
# how a held stretch is advanced: the Gauss step, or the exact flow of the
# semi-discrete model (a dense matrix of the whole grid: for coarse grids)
HELD_SCHEMES = ('gauss', 'exponential')
EXPONENTIAL_MAX_ELEMENTS = 80
# refinement passes of an extended-precision step's stage solve (docs/numerics.md)
REFINEMENTS = 1
# the square of the Gauss tableau's matrix: a smooth step's positions from its accelerations
_BUTCHER_SQUARED = tuple(map(tuple, np.array(BUTCHER) @ np.array(BUTCHER)))


def _shapes(xi: np.ndarray, h: float):
    """
    Cubic Hermite shape functions of an element of length h and their x-derivatives.

    Unknowns (w_a, w'_a, w_b, w'_b); returns arrays (3, 4, len(xi)): value,
    first and second derivative in x.
    """
    xi = np.asarray(xi, dtype=float)
    n = np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, h * (xi - 2 * xi ** 2 + xi ** 3),
                  3 * xi ** 2 - 2 * xi ** 3, h * (-xi ** 2 + xi ** 3)])
    d1 = np.array([-6 * xi + 6 * xi ** 2, h * (1 - 4 * xi + 3 * xi ** 2),
                   6 * xi - 6 * xi ** 2, h * (-2 * xi + 3 * xi ** 2)]) / h
    d2 = np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h ** 2
    return np.array([n, d1, d2])


@dataclass(frozen=True)
class HermiteGrid(Nodes):
    """
    The Hermite model's nodes: position holds nodes 1..N and the tip is node N.

    No fixed nodes: the clamp (node 0) has no deflection unknown.
    """


@dataclass
class HermiteState(ArmState):
    """
    Hub angle and rate, the beam's unknowns and their rates.

    `theta_prev` and `v_prev` are the previous step's angle and unknowns,
    kept so that code reading a two-level state (the hub rate of the last
    step) reads this one alike.  The hub's rate and the beam's velocities
    are the state proper: the Gauss scheme is a one-step method.
    `stages` caches the stage factors per (step length, rate) of this run
    (the compiled model is never written).  `momentum_at` is (v, v_rate,
    rate, hub momentum) at the end of the last step, the next step's start.
    """

    v: np.ndarray = None
    v_prev: np.ndarray = None
    rate: float = 0.0
    v_rate: np.ndarray = None
    work: float = 0.0       # hub work over the last step
    stages: dict = None     # (h, rate) -> ComplexBandedLU, oldest first
    momentum_at: tuple = None
    # (v, v_rate, their parts below double's rounding): kept by an extended-precision
    # held step, valid while v and v_rate are still the arrays named (any other
    # writer replaces them, and the low parts lapse)
    low: tuple = None

    def copy(self) -> 'HermiteState':
        # the factors are never written: a copy shares them, not the cache itself
        copied = HermiteState(self.theta, self.theta_prev, self.step, self.torque,
                              v=self.v.copy(), v_prev=self.v_prev.copy(), rate=self.rate,
                              v_rate=self.v_rate.copy(), work=self.work,
                              stages=dict(self.stages))
        low = self.low_parts()
        if low is not None:
            copied.low = (copied.v, copied.v_rate, low[0].copy(), low[1].copy())
        return copied

    def low_parts(self):
        """Give (x_low, x'_low) where they belong to the present v and v_rate, else None."""
        if self.low is not None and self.low[0] is self.v and self.low[1] is self.v_rate:
            return self.low[2], self.low[3]
        return None


@dataclass(frozen=True)
class HermiteModel(ArmModel):
    """Compiled Hermite beam: matrices and hub coupling, never written after compile."""

    beam: NondimensionalBeam
    grid: HermiteGrid
    time_step: float
    effects: Effects
    mass: Banded = field(repr=False)
    stiffness: Banded = field(repr=False)
    spin: Banded = field(repr=False)          # S = -G: thetadot^2 S x in the equations
    damping: Banded | None = field(repr=False)
    coupling: np.ndarray = field(repr=False)  # b
    rigid_inertia: float = 0.0                # J0
    cross: Banded | None = field(default=None, repr=False)   # A (extension)
    centrifugal_load: np.ndarray | None = field(default=None, repr=False)  # c (extension)
    deflection_index: np.ndarray = field(default=None, repr=False)   # v at nodes 1..N
    slope_index: np.ndarray = field(default=None, repr=False)
    axial_index: np.ndarray = field(default=None, repr=False)        # u at nodes 1..N
    n_bending: int = 0
    _band: dict = field(default_factory=dict, repr=False)
    _mass_lu: object = field(default=None, repr=False)
    # (the axial stiffness in double, or None; each element's (v_a, v'_a, v_b, v'_b)
    # numbers, -1 where fixed): the bending forces come from the elements' curvatures
    # in extended precision; None: held steps in double (EXTENDED_FROM)
    _extended: tuple | None = field(default=None, repr=False)
    held_scheme: str = HELD_SCHEMES[0]

    @classmethod
    def build(cls, beam: NondimensionalBeam, elements: int, time_step: float, *,
              effects: Effects = SIMPLE_FLEXURE, held_scheme: str = HELD_SCHEMES[0]
              ) -> 'HermiteModel':
        """
        Compile the model of `elements` elements for steps of `time_step`.

        held_scheme 'exponential' advances every held-rate stretch by the
        exact flow of the semi-discrete equations (a rate jump inside a step
        is split there as always), so that the time step adds no error to
        a piecewise-held drive; up to EXPONENTIAL_MAX_ELEMENTS elements.
        """
        if held_scheme not in HELD_SCHEMES:
            raise ValueError(f"held_scheme must be one of {', '.join(HELD_SCHEMES)}, "
                             f'got {held_scheme!r}')
        if held_scheme == 'exponential' and elements > EXPONENTIAL_MAX_ELEMENTS:
            raise ValueError(f"held_scheme 'exponential' takes at most "
                             f'{EXPONENTIAL_MAX_ELEMENTS} elements (a dense exponential), '
                             f'got {elements!r}')
        if not (isinstance(time_step, (int, float)) and np.isfinite(time_step) and time_step > 0):
            raise ValueError(f'time_step must be positive and finite, got {time_step!r}')
        if not isinstance(elements, (int, np.integer)) or isinstance(elements, bool) \
                or elements < 1:
            raise ValueError(f'grid_points (N, elements) must be an integer >= 1, '
                             f'got {elements!r}')
        parts = _assemble(beam, int(elements), effects)
        n = int(elements)
        position = np.arange(1, n + 1) / n
        tip = np.zeros(n)
        tip[-1] = 1.0
        grid = HermiteGrid(n, position, np.zeros(0), tip)
        matrices = parts['matrices']
        width = max(bandwidth(m) for m in matrices.values())
        damping = None
        if effects.damping > 0.0:
            damping = Banded.from_sparse(effects.damping * matrices['bending'])
        cross = Banded.from_sparse(matrices['cross']) if effects.extension else None
        band = {name: band_layout(matrices[name], width, width)
                for name in ('mass', 'stiffness', 'spin', 'cross')}
        band['width'] = width
        band['damping'] = band_layout(effects.damping * matrices['bending'], width, width)
        band['stage'] = (float(time_step), _stage_parts(band, float(time_step), effects))
        mass = Banded.from_sparse(matrices['mass'])
        extended = None
        if n >= EXTENDED_FROM and HAS_EXTENDED and held_scheme == 'gauss':
            extended = (Banded.from_sparse(matrices['axial']) if effects.extension else None,
                        parts['bend'])
        return cls(beam, grid, float(time_step), effects,
                   mass, Banded.from_sparse(matrices['stiffness']),
                   Banded.from_sparse(matrices['spin']), damping, parts['coupling'],
                   parts['rigid'], cross, parts['load'] if effects.extension else None,
                   parts['v'], parts['s'], parts['u'], matrices['mass'].shape[0], band,
                   mass.factor(), extended, held_scheme)

    @property
    def extended_precision(self) -> bool:
        """Whether held steps keep the state and the bending stiffness in extended precision."""
        return self._extended is not None

    # -- stage factors ------------------------------------------------------------------
    def _stage(self, stages: dict | None, h: float, rate: float) -> ComplexBandedLU:
        """
        Give the factors of M + a h (C + 2 rate A) + (a h)^2 (K - rate^2 G).

        Cached per (h, rate) in `stages`, a state's cache (None: not cached).
        """
        key = (h, rate)
        lu = None if stages is None else stages.get(key)
        if lu is None:
            compiled_h, parts = self._band['stage']
            if h != compiled_h:
                parts = _stage_parts(self._band, h, self.effects)
            base, linear, square = parts
            ab = (rate * rate) * square
            ab += base
            if linear is not None:
                ab += rate * linear
            lu = ComplexBandedLU(ab, self._band['width'], overwrite=True)
            if stages is not None:
                _cache(stages, key, lu)
        return lu

    def _products(self, x, w, spin: bool = True) -> '_Products':
        """Give the beam matrices' products with (x, x') that a stage right-hand side takes."""
        return _Products(
            self.stiffness.matvec(x), self.spin.matvec(x) if spin else None,
            self.stiffness.matvec(w), self.spin.matvec(w) if spin else None,
            self.damping.matvec(w) if self.damping is not None else None,
            self.cross.matvec(w) if self.cross is not None else None)

    def _stage_rhs(self, products: '_Products', h: float, rate: float, pull=1.0):
        """
        Give the stage system's right-hand side h f(x, x') - a h^2 (K - r^2 G) x' at a held rate r.

        f(x, x') = -(K - r^2 G) x - (C + 2 r A) x' + r^2 c is the beam rows'
        force, from `products` (`_products` of x and x').  x and x' may be
        matrices of states (one a column); `pull` then weighs the
        centrifugal load r^2 c per column (0: the linear part alone).
        """
        stiff_x, stiff_w = products.stiff_x, products.stiff_w
        if rate:
            stiff_x = stiff_x + (rate * rate) * products.spin_x
            stiff_w = stiff_w + (rate * rate) * products.spin_w
        force = -stiff_x
        if products.drag_w is not None:
            force -= products.drag_w
        if products.cross_w is not None:
            force -= (2.0 * rate) * products.cross_w
            force += (rate * rate) * np.multiply.outer(self.centrifugal_load, pull)
        return h * force - (STAGE_ROOT * h * h) * stiff_w

    # -- state ----------------------------------------------------------------------------
    @property
    def unknowns(self) -> int:
        return self.n_bending

    def initial_state(self, theta: float = 0.0) -> HermiteState:
        n = self.n_bending
        return HermiteState(theta, theta, v=np.zeros(n), v_prev=np.zeros(n), rate=0.0,
                            v_rate=np.zeros(n), stages={})

    def resumed_state(self, theta: float, rate: float, torque: float,
                      motion: BeamMotion | None = None) -> HermiteState:
        """
        Give a state at hub angle theta turning at rate.

        The deflection, its slope and their rates follow `motion` at the
        nodes (its curve's); the axial unknowns start at rest.
        """
        state = self.initial_state(theta)
        state.theta_prev, state.rate, state.torque = theta - rate * self.time_step, rate, torque
        if motion is not None:
            x = self.grid.position
            for target, values, slopes in zip((state.v, state.v_rate), motion.at(x),
                                              motion.slopes_at(x)):
                target[self.deflection_index] = values
                target[self.slope_index] = slopes
            state.v_prev = state.v.copy()
        return state

    def flat_state(self, state: HermiteState) -> np.ndarray:
        """Give the beam's unknowns and their rates as one vector (x, x')."""
        return np.concatenate([state.v, state.v_rate])

    def set_flat_state(self, state: HermiteState, y: np.ndarray) -> None:
        n = self.n_bending
        state.v, state.v_rate = y[:n].copy(), y[n:].copy()
        state.v_prev = state.v.copy()

    def tip_row(self) -> np.ndarray:
        """Give the row that reads the tip deflection off `flat_state`."""
        row = np.zeros(2 * self.n_bending)
        row[self.deflection_index[-1]] = 1.0
        return row

    # -- hub quantities --------------------------------------------------------------
    def _hub_column(self, x) -> np.ndarray:
        """Give b + A x, the beam rows' coefficient of theta''."""
        return self.coupling + self.cross.matvec(x) if self.cross is not None else self.coupling

    def _inertia(self, x, spin_x=None) -> float:
        """J(x) = J0 + 2 c.x + x.G x; `spin_x` is S x = -G x where the caller has it."""
        if spin_x is None:
            spin_x = self.spin.matvec(x)
        inertia = self.rigid_inertia - float(x @ spin_x)
        if self.centrifugal_load is not None:
            inertia += 2.0 * float(self.centrifugal_load @ x)
        return inertia

    def momentum(self, x, x_rate, rate) -> float:
        """Hub angular momentum J(x) thetadot + (b + A x).x'."""
        return self._inertia(x) * rate + float(self._hub_column(x) @ x_rate)

    def energy(self, state: HermiteState) -> float:
        """Kinetic plus strain energy; changed only by the hub's work and by damping."""
        x, w, r = state.v, state.v_rate, state.rate
        strain = 0.5 * float(x @ self.stiffness.matvec(x))
        if self._extended is not None:
            # the strain energy of a fine grid loses digits as N^4 in double, too
            low = state.low_parts()
            strain = self._bending_energy(x.astype(EXTENDED)
                                          + (low[0] if low is not None else 0.0))
            if self.axial_index is not None:
                strain += 0.5 * float(x @ _axial_force(self, x))
        return (0.5 * self._inertia(x) * r * r + r * float(self._hub_column(x) @ w)
                + 0.5 * float(w @ self.mass.matvec(w)) + strain)

    def _stage_residual(self, rhs, omega, h: float, rate: float):
        """Give rhs - (M + a h (C + 2 r A) + (a h)^2 (K + r^2 S)) omega, K_bending extended."""
        ah = np.clongdouble(STAGE_ROOT * h)
        re, im = omega.real.copy(), omega.imag.copy()

        def both(matvec):
            return matvec(re) + 1j * np.asarray(matvec(im), dtype=EXTENDED)
        bend = (self._extended_product(re.astype(EXTENDED))
                + 1j * self._extended_product(im.astype(EXTENDED)))
        stiff = bend + both(lambda y: _axial_force(self, y) + (rate * rate) * self.spin.matvec(y))
        drag = 0.0
        if self.damping is not None:
            drag = self.effects.damping * bend
        if self.cross is not None:
            drag = drag + (2.0 * rate) * both(self.cross.matvec)
        return rhs - both(self.mass.matvec) - ah * drag - (ah * ah) * stiff

    def _bending_energy(self, x) -> float:
        """
        Give 1/2 I* int v''^2 of the extended state x, from each element's curvature.

        x.K x of a smooth shape cancels as N^4 even in extended precision;
        the element's curvature is (-4 + 6 xi) d_a + (-2 + 6 xi) d_b over h, with
        d the end slopes less the chord's, a sum of squares that loses N^2 only.
        """
        da, db, h = self._chord_slopes(x)
        return float(2 * EXTENDED(self.beam.slenderness) / h * np.sum(da * da + da * db + db * db))

    def _chord_slopes(self, x):
        """Give each element's end slopes less its chord's slope, and h (x extended)."""
        bend = self._extended[1]
        padded = np.append(x, EXTENDED(0))          # index -1: the clamp's zeros
        h = EXTENDED(1) / EXTENDED(len(bend))
        va, sa, vb, sb = (padded[bend[:, k]] for k in range(4))
        chord = (vb - va) / h
        return sa - chord, sb - chord, h

    def _extended_product(self, x):
        """
        Give K_bending x in extended precision (x extended), element by element.

        K's entries are of size I* N^3 and K x of a smooth shape of size
        I* N^-1, so the matrix product loses N^4 of the digits even in long
        double, and that rounding, a new force error every step, broke the
        conserved energy at fine grids.  Written in the chord-relative slopes
        d_a, d_b (small differences taken once), each element's forces are
        6 I*/h^2 (d_a + d_b) on v_a, -that on v_b, I*/h (4 d_a + 2 d_b) on
        v'_a and I*/h (2 d_a + 4 d_b) on v'_b: the same K x, without the loss.
        """
        da, db, h = self._chord_slopes(x)
        slender = EXTENDED(self.beam.slenderness)
        shear = (6 * slender / (h * h)) * (da + db)
        out = np.zeros(len(x) + 1, dtype=EXTENDED)     # the last: the clamp's, dropped
        bend = self._extended[1]
        # each column numbers every unknown at most once: plain fancy adds are exact
        out[bend[:, 0]] += shear
        out[bend[:, 1]] += (slender / h) * (4 * da + 2 * db)
        out[bend[:, 2]] -= shear
        out[bend[:, 3]] += (slender / h) * (2 * da + 4 * db)
        return out[:-1]

    # -- stepping ----------------------------------------------------------------------
    def _jump(self, state: HermiteState, rate: float) -> None:
        """Jump the hub's rate to `rate`, keeping the beam's momentum M x' + thetadot (b + A x)."""
        change = rate - state.rate
        if change:
            low = state.low_parts()
            state.v_rate = state.v_rate - change * self._mass_lu.solve(
                self._hub_column(state.v))
            state.rate = rate
            if low is not None:         # the jump is a double increment: the low parts stay
                state.low = (state.v, state.v_rate, *low)

    def _advance(self, state: HermiteState, h: float) -> None:
        """One Gauss step of length h at the state's (held) rate."""
        r = state.rate
        if self._extended is not None:
            self._extended_step(state, h, r)
        else:
            state.v, state.v_rate = self._held_step(state.stages, state.v, state.v_rate, r, h)
        state.theta += r * h

    def _extended_step(self, state: HermiteState, h: float, rate: float) -> None:
        """
        `_held_step` with the state and the bending forces in extended precision.

        The stage system is still solved in double: its rounding is relative
        to the stage unknowns, which are increments, and costs no digits of
        the state (measured: docs/numerics.md).  The spin, damping and axial
        terms are well conditioned and taken in double.
        """
        low = state.low_parts()
        x = state.v.astype(EXTENDED)
        w = state.v_rate.astype(EXTENDED)
        if low is not None:
            x += low[0]
            w += low[1]
        bend_x, bend_w = self._extended_product(x), self._extended_product(w)
        xd, wd = state.v, state.v_rate
        stiff_x, stiff_w = bend_x + _axial_force(self, xd), bend_w + _axial_force(self, wd)
        if rate:
            stiff_x += (rate * rate) * self.spin.matvec(xd)
            stiff_w += (rate * rate) * self.spin.matvec(wd)
        force = -stiff_x
        if self.damping is not None:
            force -= self.effects.damping * bend_w
        if self.cross is not None:
            force -= (2.0 * rate) * self.cross.matvec(wd)
            force += (rate * rate) * self.centrifugal_load
        rhs = h * force - np.clongdouble(STAGE_ROOT * h * h) * stiff_w
        lu = self._stage(state.stages, h, rate)
        omega = lu.solve(rhs.astype(complex))
        # one pass of refinement against the extended stiffness: the factors hold
        # the double one, whose rounding would otherwise break the conserved energy
        for _ in range(REFINEMENTS):
            omega = omega + lu.solve(self._stage_residual(rhs, omega, h, rate).astype(complex))
        dx, dw = step_update(h, np.zeros(len(xd)), omega)
        x += h * w
        x += dx
        w += dw
        state.v, state.v_rate = x.astype(float), w.astype(float)
        state.low = (state.v, state.v_rate, x - state.v, w - state.v_rate)

    def _held_step(self, stages, x, w, rate: float, h: float, pull=1.0):
        """
        Give (x, x') after one Gauss step of length h at the held rate from (x, x').

        `stages` is a state's cache (None: not cached); x and w may be
        matrices of states, one a column, with `pull` as in `_stage_rhs`.
        """
        if self.held_scheme == 'exponential':
            flow, load = self._exponential(stages, h, rate)
            y = flow @ np.concatenate((x, w))
            y += np.multiply.outer(load, pull) if x.ndim == 2 else load * pull
            return y[:len(x)], y[len(x):]
        lu = self._stage(stages, h, rate)
        operator = self._held_operator(stages, h, rate) if x.ndim == 1 else None
        if operator is None:
            rhs = self._stage_rhs(self._products(x, w, spin=bool(rate)), h, rate, pull)
        else:
            rhs = csr_product(operator, np.concatenate((x, w))).view(complex)
            if self.cross is not None:
                rhs = rhs + (h * rate * rate * pull) * self.centrifugal_load
        dx, dw = step_update(h, w, lu.solve(rhs))
        return x + dx, w + dw

    def _exponential(self, stages, h: float, rate: float):
        """
        Give (E, e) with the exact held-rate flow over h: (x, x') -> E (x, x') + e.

        y' = F y + g with F = [[0, I], [-M^-1 (K - r^2 G), -M^-1 (C + 2 r A)]]
        and g = (0, M^-1 r^2 c); E = exp(F h), e = int_0^h exp(F s) ds g,
        both from one exponential of the bordered matrix [[F, g], [0, 0]] h.
        Cached per (h, rate) in a state's cache.  Without damping and the
        axial coupling the beam rows are M x'' + (K - r^2 G) x = 0, symmetric:
        then the flow comes from their modes (`_modal_flow`), which a rate
        keeps for every duration its pieces take.
        """
        from scipy.linalg import expm
        key = ('exponential', h, rate)
        cached = None if stages is None else stages.get(key)
        if cached is not None:
            return cached
        n = self.n_bending
        if self.damping is None and self.cross is None:
            cached = (self._modal_flow(stages, h, rate), np.zeros(2 * n))
            if stages is not None:
                _cache(stages, key, cached)
            return cached
        mass = self.mass.to_dense()
        stiff = self.stiffness.to_dense() + (rate * rate) * self.spin.to_dense()
        drag = np.zeros((n, n))
        if self.damping is not None:
            drag += self.damping.to_dense()
        load = np.zeros(n)
        if self.cross is not None:
            drag += (2.0 * rate) * self.cross.to_dense()
            load = (rate * rate) * self.centrifugal_load
        solved = np.linalg.solve(mass, np.column_stack([stiff, drag, load]))
        bordered = np.zeros((2 * n + 1, 2 * n + 1))
        bordered[:n, n:2 * n] = np.eye(n)
        bordered[n:2 * n, :n] = -solved[:, :n]
        bordered[n:2 * n, n:2 * n] = -solved[:, n:2 * n]
        bordered[n:2 * n, 2 * n] = solved[:, 2 * n]
        flow = expm(bordered * h)
        cached = (np.ascontiguousarray(flow[:2 * n, :2 * n]), flow[:2 * n, 2 * n].copy())
        if stages is not None:
            _cache(stages, key, cached)
        return cached

    def _modal_flow(self, stages, h: float, rate: float) -> np.ndarray:
        """
        Give exp(F h) of the undamped held-rate rows M x'' + (K - r^2 G) x = 0 from their modes.

        With (K - r^2 G) V = M V diag(lam), V' M V = I, each modal coordinate
        q = V' M x moves as q'' = -lam q over h: by cos and sin where lam > 0,
        cosh and sinh where the spin has softened a mode below zero.  The
        modes are cached in a state's cache by the rows they solve, so a
        rate's pieces of other lengths (a step split at a rate jump) cost
        three products each, and so do rates that differ only below the
        rows' rounding (a piece's rate, its angle over its length).
        """
        stiffness = self.stiffness.to_dense() + (rate * rate) * self.spin.to_dense()
        key = ('modes', stiffness.tobytes())
        modes = None if stages is None else stages.get(key)
        if modes is None:
            from scipy.linalg import eigh
            mass = self.mass.to_dense()
            lam, shapes = eigh(stiffness, mass)
            modes = (lam, shapes, shapes.T @ mass)
            if stages is not None:
                _cache(stages, key, modes)
        lam, shapes, project = modes
        n = self.n_bending
        # q(h) = c q(0) + s q'(0), q'(h) = -lam s q(0) + c q'(0)
        c, s = np.ones(n), np.full(n, float(h))
        up, down = lam > 0.0, lam < 0.0
        root = np.sqrt(lam[up])
        c[up], s[up] = np.cos(root * h), np.sin(root * h) / root
        root = np.sqrt(-lam[down])
        c[down], s[down] = np.cosh(root * h), np.sinh(root * h) / root
        flow = np.empty((2 * n, 2 * n))
        flow[:n, :n] = (shapes * c) @ project
        flow[:n, n:] = (shapes * s) @ project
        flow[n:, :n] = (shapes * (-lam * s)) @ project
        flow[n:, n:] = flow[:n, :n]
        return flow

    def _held_operator(self, stages, h: float, rate: float):
        """
        Give R with a held step's right-hand side = R (x, x') + the load; None at first.

        The right-hand side h f(x, x') - a h^2 (K - r^2 G) x' (f as in
        `_stage_rhs` without the load) is linear in (x, x') with complex
        coefficients; R holds its real and imaginary rows interleaved, so
        one real sparse product gives the complex vector in place.  It is
        built on a rate's second step, so that a rate that changes every
        step (a smooth profile, the torque drive) does not build one per step.
        """
        if stages is None:
            return None
        key = ('held', h, rate)
        operator = stages.get(key, False)
        if operator is False:               # first sight: remember, build next time
            _cache(stages, key, None)
            return None
        if operator is None:
            n = self.n_bending
            stiff = self.stiffness.sparse() + (rate * rate) * self.spin.sparse()
            drag = sparse.csr_matrix((n, n))
            if self.damping is not None:
                drag = drag + self.damping.sparse()
            if self.cross is not None:
                drag = drag + (2.0 * rate) * self.cross.sparse()
            real = sparse.hstack([-h * stiff, -h * drag - (STAGE_ROOT.real * h * h) * stiff])
            imag = sparse.hstack([sparse.csr_matrix((n, n)), -(STAGE_ROOT.imag * h * h) * stiff])
            order = np.column_stack([np.arange(n), np.arange(n) + n]).ravel()
            operator = sparse.csr_matrix(sparse.vstack([real, imag]).tocsr()[order])
            operator.sort_indices()
            stages[key] = operator
        return operator

    def step_rates(self, state: HermiteState, pieces) -> float:
        """
        Advance one step made of pieces (duration, rate) held in turn.

        A piece may also be a gauss_legendre.SmoothPiece, the hub's motion
        given at its stage times (`_smooth_advance`).  The durations add up
        to the step.  Returns the mean hub torque.
        """
        start_momentum = self._start_momentum(state)
        theta, x = state.theta, state.v
        work, total = 0.0, 0.0
        # the momentum is a pure function of (x, x', rate): where a piece does not
        # change them (no jump), the value in hand is reused rather than recomputed
        before = end = start_momentum
        for piece in pieces:
            smooth = isinstance(piece, SmoothPiece)
            duration, rate = (piece.duration, piece.start_rate) if smooth else piece
            old_rate = state.rate
            after = before
            if rate != old_rate:
                self._jump(state, rate)
                after = self.momentum(state.v, state.v_rate, rate)
            if smooth:
                driven = self._smooth_advance(state, piece)
                end = self.momentum(state.v, state.v_rate, state.rate)
            else:
                self._advance(state, duration)
                end = self.momentum(state.v, state.v_rate, rate)
                driven = rate * (end - after)
            # an impulse works at the mean of the rates it joins; a held rate at itself
            work += 0.5 * (old_rate + rate) * (after - before) + driven
            total += duration
            before = end
        state.theta_prev, state.v_prev = theta, x
        state.step += 1
        state.torque = (end - start_momentum) / total
        state.work = work
        state.momentum_at = (state.v, state.v_rate, state.rate, end)
        return state.torque

    def _smooth_advance(self, state: HermiteState, piece: SmoothPiece) -> float:
        """
        One Gauss step over a piece whose hub rate and acceleration change within it.

        The beam rows' coefficients are taken at each stage's own time, so
        the two stages no longer share one matrix: the stage accelerations
        k_1, k_2 solve the real coupled system

            M k_j + h sum_m a_jm D_j k_m + h^2 sum_m (a^2)_jm K_j k_m
                = f_j - D_j x'0 - K_j (x0 + c_j h x'0),

        D_j = C + 2 r_j A, K_j = K + r_j^2 S + alpha_j A, f_j = r_j^2 c -
        alpha_j b (r, alpha the hub's rate and acceleration at stage j),
        unknowns interleaved node by node so that it stays banded.  With the
        rate held it is the held step (the same collocation).  Returns the
        hub's work over the piece, by the scheme's quadrature of rate x torque.
        """
        h, band, w = piece.duration, self._band, self._band['width']
        n = self.n_bending
        x0, w0 = state.v, state.v_rate
        # a fine grid keeps its state and bending forces in extended precision here too,
        # its double factors refined once against them (as `_extended_step`)
        extended = self._extended is not None
        xe, we = x0, w0
        if extended:
            low = state.low_parts()
            xe, we = x0.astype(EXTENDED), w0.astype(EXTENDED)
            if low is not None:
                xe += low[0]
                we += low[1]
        square = _BUTCHER_SQUARED
        cross = self.cross is not None
        stiff, drag, loads = [], [], []
        for j in range(2):
            r, alpha = piece.motion[j + 1]
            k_band = band['stiffness'] + (r * r) * band['spin']
            d_band = band['damping'] if self.damping is not None else None
            ye = xe + (NODES[j] * h) * we
            y = ye.astype(float) if extended else ye
            if extended:
                load = -(self._extended_product(ye) + _axial_force(self, y))
            else:
                load = -self.stiffness.matvec(y)
            load = load - (r * r) * self.spin.matvec(y) - alpha * self.coupling
            if self.damping is not None:
                load -= self.effects.damping * self._extended_product(we) if extended \
                    else self.damping.matvec(w0)
            if cross:
                k_band = k_band + alpha * band['cross']
                d_band = (2.0 * r) * band['cross'] + (d_band if d_band is not None else 0.0)
                load -= alpha * self.cross.matvec(y) + (2.0 * r) * self.cross.matvec(w0)
                load += (r * r) * self.centrifugal_load
            stiff.append(k_band)
            drag.append(d_band)
            loads.append(load)
        wide = 2 * w + 1
        ab = np.zeros((3 * wide + 1, 2 * n), order='F')
        for j in range(2):
            for m in range(2):
                block = (h * h * square[j][m]) * stiff[j]
                if drag[j] is not None:
                    block += (h * BUTCHER[j][m]) * drag[j]
                if j == m:
                    block += band['mass']
                # entry (i, k) of block (j, m) is entry (2i + j, 2k + m) of the whole
                start = 2 * wide - 2 * w + j - m
                ab[start:start + 2 * wide:2, m::2] = block[w:3 * w + 1]
        rhs = np.empty(2 * n)
        rhs[0::2], rhs[1::2] = (np.asarray(load, dtype=float) for load in loads)
        lu, pivots, info = lapack.dgbtrf(ab, wide, wide, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f'smooth stage system is singular (LAPACK dgbtrf '
                                        f'info={info})')
        solved, _ = lapack.dgbtrs(lu, wide, wide, rhs, pivots)
        k = (solved[0::2], solved[1::2])
        if extended:
            # one pass of refinement against the extended bending forces, as a held step
            residual = np.empty(2 * n)
            for j in range(2):
                r, alpha = piece.motion[j + 1]
                u = (h * h) * (square[j][0] * k[0] + square[j][1] * k[1])
                v = h * (BUTCHER[j][0] * k[0] + BUTCHER[j][1] * k[1])
                bend_u = self._extended_product(u.astype(EXTENDED))
                got = self.mass.matvec(k[j]) + bend_u + _axial_force(self, u) \
                    + (r * r) * self.spin.matvec(u)
                if self.damping is not None:
                    got = got + self.effects.damping * self._extended_product(v.astype(EXTENDED))
                if cross:
                    got = got + alpha * self.cross.matvec(u) + (2.0 * r) * self.cross.matvec(v)
                residual[j::2] = np.asarray(loads[j] - got, dtype=float)
            correction, _ = lapack.dgbtrs(lu, wide, wide, residual, pivots)
            solved = solved + correction
            k = (solved[0::2], solved[1::2])
        work = 0.0
        for j in range(2):          # the hub torque at each stage, from the hub's row
            r, alpha = piece.motion[j + 1]
            x = x0 + (NODES[j] * h) * w0 + (h * h) * (square[j][0] * k[0] + square[j][1] * k[1])
            v = w0 + h * (BUTCHER[j][0] * k[0] + BUTCHER[j][1] * k[1])
            torque = self._inertia(x) * alpha + 2.0 * r * float(-x @ self.spin.matvec(v)) \
                + float(self._hub_column(x) @ k[j])
            if self.centrifugal_load is not None:
                torque += 2.0 * r * float(self.centrifugal_load @ v)
            work += WEIGHTS[j] * h * r * torque
        x1 = xe + h * we + (h * h) * (WEIGHTS[0] * (1.0 - NODES[0]) * k[0]
                                      + WEIGHTS[1] * (1.0 - NODES[1]) * k[1])
        w1 = we + h * (WEIGHTS[0] * k[0] + WEIGHTS[1] * k[1])
        state.v, state.v_rate = np.asarray(x1, dtype=float), np.asarray(w1, dtype=float)
        if extended:
            state.low = (state.v, state.v_rate, x1 - state.v, w1 - state.v_rate)
        state.rate = piece.end_rate
        state.theta += piece.angle
        return work

    def _start_momentum(self, state: HermiteState) -> float:
        """
        Give the hub momentum of the state, the last step's end value where it still holds.

        The model never writes into a state's arrays, it replaces them, so
        the very arrays the value was taken of (and the rate) identify it.
        """
        known = state.momentum_at
        if known is not None and known[0] is state.v and known[1] is state.v_rate \
                and known[2] == state.rate:
            return known[3]
        return self.momentum(state.v, state.v_rate, state.rate)

    def momentum_form(self, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """
        (Q, l) with the hub momentum at a held `rate` = y.Q y + l.y + J0 rate.

        y is `flat_state` (x, x'); the momentum is J(x) rate + (b + A x).x'
        with J(x) = J0 - x.S x + 2 c.x (`momentum`), quadratic in y.
        """
        n = self.n_bending
        q = np.zeros((2 * n, 2 * n))
        q[:n, :n] = -rate * self.spin.to_dense()
        linear = np.concatenate([np.zeros(n), self.coupling])
        if self.cross is not None:
            a = self.cross.to_dense()
            q[n:, :n] = 0.5 * a
            q[:n, n:] = 0.5 * a.T
        if self.centrifugal_load is not None:
            linear[:n] = 2.0 * rate * self.centrifugal_load
        return q, linear

    def finish_held_step(self, state: HermiteState, previous: np.ndarray,
                         change: float) -> None:
        """
        Give a step taken at the held rate by a transition product its outputs.

        `previous` is the flat state the step started from, `change` the hub
        momentum's change over the step; the state holds its end.  The
        torque and the work are step_rates' for one piece with no jump.
        """
        state.v_prev = previous[:self.n_bending].copy()
        state.torque = change / self.time_step
        state.work = state.rate * change

    def step_angle(self, state: HermiteState, theta_next: float) -> float:
        """
        Advance with the hub angle prescribed at the next level (rate held over the step).

        Returns the mean hub torque over the step (what the motor delivers).
        """
        h = self.time_step
        return self.step_rates(state, ((h, (theta_next - state.theta) / h),))

    def torque_rate(self, state: HermiteState, theta_next: float) -> float:
        """Give the hub rate of step_angle's torque: the rate held over the step."""
        return (theta_next - state.theta) / self.time_step

    def step_torque(self, state: HermiteState, torque: float) -> float:
        """
        Advance with the hub torque held over the step; the hub turns freely.

        The hub row borders the stage system: generalized velocities (x', thetadot),
        mass [[M, b + A x], [(b + A x)^T, J(x)]].  The coefficients that depend
        on the shape and the rate are taken at the step's middle, found by
        iterating the step (TORQUE_PASSES): symmetric in time, so the energy
        of a free arm does not drift.
        """
        torque = float(torque)
        self._commit(state, self._torque_step(state, torque), torque)
        return state.torque

    def step_torque_with(self, state: HermiteState, torque: float, hub) -> float:
        """
        Advance as step_torque, with the friction law `hub` (hub.FrictionLaw) at the hub.

        The law is set-valued (Moreau): a hub that is at rest, or would
        stop within the step, is held at rest over the step (`step_rates`
        at rate 0) if the torque that takes stays within the grip
        (`hub.grip`: the breakaway torque); otherwise it slides with
        the Coulomb torque against its motion and the viscous torque as
        damping on the hub row of the stage system, so it is solved with the
        hub's own step.  `hub.torque` is the friction over the step.
        """
        torque = float(torque)
        if state.rate != 0.0:
            coulomb = -math.copysign(hub.coulomb, state.rate)
            slide = self._torque_step(state, torque + coulomb, hub.viscous)
            if hub.grip(state.rate, state.rate + slide[3]) is None:
                return self._slide(state, torque, coulomb, slide, hub)
        grip = hub.grip(state.rate, 0.0)
        held = state.copy()
        hold = self.step_rates(held, ((self.time_step, 0.0),)) - torque
        if abs(hold) <= grip:
            for name in ('theta', 'theta_prev', 'step', 'v', 'v_prev', 'rate', 'v_rate', 'work'):
                setattr(state, name, getattr(held, name))
            state.torque = torque
            hub.torque = hold
            return torque
        coulomb = math.copysign(hub.coulomb, hold)
        return self._slide(state, torque, coulomb,
                           self._torque_step(state, torque + coulomb, hub.viscous), hub)

    def _slide(self, state, torque, coulomb, step, hub) -> float:
        """Commit a sliding step; the friction is its Coulomb and mean viscous torque."""
        self._commit(state, step, torque)
        hub.torque = coulomb - hub.viscous * step[2] / self.time_step
        return torque

    def _torque_step(self, state: HermiteState, torque: float, viscous: float = 0.0):
        """Give (dx, dx', dtheta, dthetadot) of a torque-driven step, the state unchanged."""
        r = state.rate
        x, w = state.v, state.v_rate
        # every pass steps from the same (x, x'): their products are taken once
        products = self._products(x, w)
        x_mid, r_mid = x, r
        for _ in range(TORQUE_PASSES):
            dx, dw, dtheta, drate = self._torque_pass(state.stages, x, w, products, r, torque,
                                                      x_mid, r_mid, viscous)
            x_mid, r_mid = x + 0.5 * dx, r + 0.5 * drate
        return dx, dw, dtheta, drate

    @staticmethod
    def _commit(state: HermiteState, step, torque: float) -> None:
        dx, dw, dtheta, drate = step
        x, w, r = state.v, state.v_rate, state.rate
        state.theta_prev, state.v_prev = state.theta, x
        state.v, state.v_rate = x + dx, w + dw
        state.theta += dtheta
        state.rate = r + drate
        state.step += 1
        state.torque = torque
        state.work = torque * dtheta

    def _torque_pass(self, stages, x, w, products, r, torque, x_c, r_c, viscous=0.0):
        """
        One bordered Gauss step from (x, x', r) with the coefficients frozen at (x_c, r_c).

        `products` is `_products(x, x')`; `viscous` is a damping torque per
        unit hub rate on the hub row.
        """
        h = self.time_step
        lu = self._stage(stages, h, r_c)
        column = self._hub_column(x_c)
        spin_c = products.spin_x if x_c is x else self.spin.matvec(x_c)
        gyro = -spin_c      # c + G x
        if self.centrifugal_load is not None:
            gyro = gyro + self.centrifugal_load
        ah = STAGE_ROOT * h
        hub_force = torque - 2.0 * r_c * float(gyro @ w)
        pivot = self._inertia(x_c, spin_c)
        if viscous:
            hub_force -= viscous * r
            pivot = pivot + ah * viscous
        rhs_hub = h * hub_force
        # both right-hand sides in LAPACK's (Fortran) order: no copy on the way in
        rhs = np.empty((len(x), 2), dtype=complex, order='F')
        rhs[:, 0] = self._stage_rhs(products, h, r_c)
        rhs[:, 1] = column
        solved = lu.solve(rhs)
        y_rhs, y_col = solved[:, 0], solved[:, 1]
        row = column + (2.0 * ah * r_c) * gyro
        omega_hub = (rhs_hub - row @ y_rhs) / (pivot - row @ y_col)
        omega = y_rhs - y_col * omega_hub
        dx, dw = step_update(h, w, omega)
        dtheta, drate = step_update(h, r, omega_hub)
        return dx, dw, dtheta, drate

    # -- outputs -----------------------------------------------------------------------
    def deflection(self, state: HermiteState) -> np.ndarray:
        """Deflection at nodes 1..N."""
        return state.v[self.deflection_index]

    def beam_motion(self, state: HermiteState) -> BeamMotion:
        """Deflection and rate at the clamp and the nodes (the tip is node N)."""
        x = np.concatenate([[0.0], self.grid.position])

        def along(values, index):
            return np.concatenate([[0.0], values[index]])
        return BeamMotion(x, along(state.v, self.deflection_index),
                          along(state.v_rate, self.deflection_index),
                          slope=along(state.v, self.slope_index),
                          slope_rate=along(state.v_rate, self.slope_index))

    def is_finite(self, state: HermiteState) -> bool:
        return bool(np.all(np.isfinite(state.v)) and np.all(np.isfinite(state.v_rate))
                    and np.isfinite(state.theta) and np.isfinite(state.rate))

    def tip_deflection(self, state: HermiteState) -> float:
        return float(state.v[self.deflection_index[-1]])

    def tip_extension(self, state: HermiteState) -> float:
        if self.axial_index is None:
            return 0.0
        return float(state.v[self.axial_index[-1]])

    def root_moment(self, state: HermiteState) -> float:
        """Bending moment at the clamp, I* v''(0), from the first element."""
        h = self.grid.dx
        v1, s1 = state.v[self.deflection_index[0]], state.v[self.slope_index[0]]
        return self.beam.slenderness * float(6.0 * v1 / h ** 2 - 2.0 * s1 / h)

    def root_row(self) -> np.ndarray:
        """Give the row with `root_moment` = row @ `flat_state` (from the first element)."""
        h, row = self.grid.dx, np.zeros(2 * self.n_bending)
        row[self.deflection_index[0]] = self.beam.slenderness * 6.0 / h ** 2
        row[self.slope_index[0]] = -self.beam.slenderness * 2.0 / h
        return row

    def rate(self, state: HermiteState) -> float:
        return state.rate

    def time(self, state: HermiteState) -> float:
        return state.step * self.time_step

    # -- modes -------------------------------------------------------------------------
    def modes(self, count: int, spin: float = 0.0, hub: str = 'clamped'):
        """
        Natural frequencies and mass-normalised shapes at the constant rate `spin`.

        hub='free': the hub turns freely (fd.lowest_free_hub_modes), as a
        torque-driven arm's does.
        """
        count = min(count, self.mass.n)
        offsets = set(self.stiffness.diagonals) | set(self.spin.diagonals)
        zero = np.zeros(0)
        stiffness = Banded(self.mass.n, {
            k: self.stiffness.diagonals.get(k, zero) + spin ** 2 * self.spin.diagonals.get(k, zero)
            if k in self.stiffness.diagonals and k in self.spin.diagonals
            else (self.stiffness.diagonals[k] if k in self.stiffness.diagonals
                  else spin ** 2 * self.spin.diagonals[k])
            for k in offsets})
        if check_hub(hub) == 'free':
            w2, shapes = lowest_free_hub_modes(stiffness, self.mass, self.coupling,
                                               self.rigid_inertia, count)
        else:
            w2, shapes = lowest_modes(stiffness, self.mass, count)
        return np.sqrt(np.maximum(w2, 0.0)), shapes

    def natural_frequencies(self, count: int, spin: float = 0.0, hub: str = 'clamped'
                            ) -> np.ndarray:
        return self.modes(count, spin, hub)[0]

    def step_frequencies(self, count: int, spin: float = 0.0) -> np.ndarray:
        """Give the first modes' frequencies at the held rate as the held scheme rings them."""
        return np.array([self._rung(float(v)) for v in self.natural_frequencies(count, spin)])

    def step_frequency(self, mode: int, spin: float = 0.0) -> float:
        """Give the mode's frequency at the held rate as the held scheme rings it."""
        frequencies = self.natural_frequencies(mode, spin)
        if mode > len(frequencies):
            raise ValueError(f'mode {mode} does not exist on {self.grid.cells} elements')
        return self._rung(float(frequencies[mode - 1]))

    def _rung(self, w: float) -> float:
        """Give a frequency of the semi-discrete model as the held steps ring it."""
        if w <= 0:
            return 0.0
        if self.held_scheme == 'exponential':
            return w               # the exact flow: no phase error
        return w * (1.0 + phase_error_per_period(w, self.time_step))

    def mode_amplitudes(self, state: HermiteState, count: int) -> np.ndarray:
        """Free-vibration amplitude of each of the first modes (hub at rest)."""
        frequency, shapes = self.modes(count)
        q = shapes.T @ self.mass.matvec(state.v)
        qd = shapes.T @ self.mass.matvec(state.v_rate)
        return np.hypot(q, qd / frequency)

    def transition(self, rate: float, state: HermiteState | None = None) -> Transition:
        """
        Give one held-rate step on `flat_state` as a transition.Transition: y -> A y + g.

        The step's own arithmetic (`_held_step`) applied to every unit state
        at once, one banded solve with 2 n right-hand sides, so a long held
        stretch costs one matrix product a step.  `Transition.probe` builds
        the same map by one model step per unit state, several times dearer.
        The exact flow is its own map: the one flow, from `state`'s
        cache where the state's own steps at this rate already took it.
        """
        n, h = self.n_bending, self.time_step
        if self.held_scheme == 'exponential':
            flow, load = self._exponential(None if state is None else state.stages, h, rate)
            return Transition(flow, load)
        eye, zero = np.eye(n), np.zeros((n, n))
        x, w = self._held_step(None, np.hstack([eye, zero]), np.hstack([zero, eye]), rate, h,
                               pull=np.zeros(2 * n))
        x0, w0 = self._held_step(None, np.zeros(n), np.zeros(n), rate, h)
        return Transition(np.vstack([x, w]), np.concatenate([x0, w0]))


class _Products(NamedTuple):
    """K x, S x, K x', S x', C x', A x' of one state (None: absent, or not taken)."""

    stiff_x: np.ndarray
    spin_x: np.ndarray | None
    stiff_w: np.ndarray
    spin_w: np.ndarray | None
    drag_w: np.ndarray | None
    cross_w: np.ndarray | None


def _stage_parts(band: dict, h: float, effects: Effects):
    """
    Give (B, L, Q) with the stage matrix at the hub rate r = B + r L + r^2 Q, in band layout.

    M + a h (C + 2 r A) + (a h)^2 (K + r^2 S) as a polynomial in r: the
    torque drive factors it at a new rate every pass, and these parts make
    that two array operations.  L is None without extension (A = 0).
    """
    ah = STAGE_ROOT * h
    damping = band['damping'] if effects.damping > 0.0 else None
    base = stage_matrix(band['mass'], damping, band['stiffness'], h)
    linear = (2.0 * ah) * band['cross'] if effects.extension else None
    return base, linear, (ah * ah) * band['spin']


def _axial_force(model: HermiteModel, x: np.ndarray):
    """Give the axial part of K x (with extension; else 0), where the model is extended."""
    axial = model._extended[0]
    return 0.0 if axial is None else axial.matvec(x)


def _cache(stages: dict, key, value) -> None:
    """Keep `value` in a state's cache, the oldest entry out when it is full."""
    while len(stages) >= _CACHE_SIZE:
        stages.pop(next(iter(stages)))
    stages[key] = value


def _dof_map(elements: int, extension: bool):
    """
    Give the unknowns' numbers, node by node, so that every matrix is banded.

    Node 0 (the clamp) has v = v' = u = 0; only u'(0) is free with extension.
    Returns per-node arrays (length N+1, -1 where fixed) for v, v', u, u'.
    """
    count = 0
    v, s, u, t = (np.full(elements + 1, -1) for _ in range(4))
    if extension:
        t[0] = 0
        count = 1
    for i in range(1, elements + 1):
        v[i], s[i] = count, count + 1
        count += 2
        if extension:
            u[i], t[i] = count, count + 1
            count += 2
    return v, s, u, t, count


def _assemble(beam: NondimensionalBeam, elements: int, effects: Effects) -> dict:
    """Element integrals by 5-point Gauss quadrature, gathered into sparse matrices."""
    r0, slender = beam.hub_radius, beam.slenderness
    h = 1.0 / elements
    v_idx, s_idx, u_idx, t_idx, n = _dof_map(elements, effects.extension)
    names = ('mass', 'bending', 'axial', 'spin_mass', 'tension', 'cross')
    dense = {k: _Triplets(n) for k in names}
    coupling, load = np.zeros(n), np.zeros(n)
    shape = _shapes(_GAUSS_X, h)
    n0, n1 = shape[0], shape[1]
    mu, jp = effects.payload_mass, effects.payload_inertia
    # every element at once (a loop over them dominated a fine grid's compile);
    # each matrix's entries are summed in the element-by-element order
    elems = np.arange(elements)
    x = r0 + (elems[:, None] + _GAUSS_X) * h       # distance from the hub axis, per element
    xb = (elems[:, None] + _GAUSS_X) * h            # distance from the clamp
    w = _GAUSS_W * h
    tension = r0 * (1.0 - xb) + 0.5 * (1.0 - xb ** 2) + mu * (r0 + 1.0)
    bend = np.stack([v_idx[:-1], s_idx[:-1], v_idx[1:], s_idx[1:]], axis=1)
    mass = (n0 * w) @ n0.T
    slope_gram = (n1 * w) @ n1.T
    parts = {k: [] for k in names}
    parts['mass'].append((bend, bend, mass))
    parts['spin_mass'].append((bend, bend, mass))
    parts['bending'].append((bend, bend, slender * (shape[2] * w) @ shape[2].T))
    parts['tension'].append((bend, bend, (n1[None] * (w * tension)[:, None, :]) @ n1.T))
    coupling_parts = [(bend, ((n0 * w) @ x.T).T)]
    if effects.rotary_inertia:
        # 1/2 I* int (v' + thetadot)^2, the thesis's form + (thetadot v')^2
        parts['mass'].append((bend, bend, slender * slope_gram))
        if effects.rotary_inertia_form == 'thesis':
            parts['spin_mass'].append((bend, bend, slender * slope_gram))
        coupling_parts.append((bend, np.broadcast_to(slender * (n1 @ w), (elements, 4))))
    if effects.extension:
        axial = np.stack([u_idx[:-1], t_idx[:-1], u_idx[1:], t_idx[1:]], axis=1)
        parts['mass'].append((axial, axial, mass))
        parts['spin_mass'].append((axial, axial, mass))
        parts['axial'].append((axial, axial, slope_gram))      # EA = 1
        parts['cross'].append((bend, axial, mass))             # int v' ... u on v rows
        parts['cross'].append((axial, bend, -mass))
        _scatter_elements(load, [(axial, ((n0 * w) @ x.T).T)])
    for name, given in parts.items():
        if given:
            dense[name].add_elements(given)
    _scatter_elements(coupling, coupling_parts)
    rigid = beam.rigid_inertia
    tip_v, tip_s = v_idx[-1], s_idx[-1]
    if effects.has_payload:
        dense['mass'].add(tip_v, tip_v, mu)
        dense['mass'].add(tip_s, tip_s, jp)
        dense['spin_mass'].add(tip_v, tip_v, mu)
        coupling[tip_v] += mu * (r0 + 1.0)
        coupling[tip_s] += jp
        rigid += mu * (r0 + 1.0) ** 2 + jp
        if effects.extension:
            tip_u = u_idx[-1]
            dense['mass'].add(tip_u, tip_u, mu)
            dense['spin_mass'].add(tip_u, tip_u, mu)
            dense['cross'].add(tip_v, tip_u, mu)
            dense['cross'].add(tip_u, tip_v, -mu)
            load[tip_u] += mu * (r0 + 1.0)
    if effects.rotary_inertia:
        rigid += slender
    matrices = {name: triplets.matrix() for name, triplets in dense.items()}
    spin = -matrices['spin_mass']
    if effects.centrifugal_stiffening:
        spin = spin + matrices['tension']
    matrices['spin'] = spin
    matrices['stiffness'] = matrices['bending'] + matrices['axial']
    keep = lambda idx: idx[idx >= 0]    # noqa: E731
    return {'matrices': matrices, 'coupling': coupling, 'load': load, 'rigid': rigid,
            'v': keep(v_idx), 's': keep(s_idx), 'u': keep(u_idx) if effects.extension else None,
            'bend': bend}


class _Triplets:
    """
    Entries of an n x n matrix as (row, column, value), summed when it is built.

    At fine grids an n x n array costs more than the run (issue: a run-time
    grid change must not stall the node), so no dense matrix is ever formed.
    """

    def __init__(self, n: int):
        self.n = n
        self.rows, self.cols, self.values = [], [], []

    def add(self, row: int, col: int, value: float) -> None:
        self.rows.append(np.atleast_1d(row))
        self.cols.append(np.atleast_1d(col))
        self.values.append(np.atleast_1d(float(value)))

    def add_elements(self, parts) -> None:
        """
        Add a block per element: parts, in the order they add up, are (rows, cols, blocks).

        rows and cols (elements x 4) number each element's unknowns (-1 where
        fixed); blocks are (elements x 4 x 4), or one 4 x 4 for all.  The
        entries go element by element, each in the order of `parts`.
        """
        count = parts[0][0].shape[0]
        full = (count, 4, 4)
        rows = np.stack([np.broadcast_to(r[:, :, None], full) for r, _, _ in parts], axis=1)
        cols = np.stack([np.broadcast_to(c[:, None, :], full) for _, c, _ in parts], axis=1)
        values = np.stack([np.broadcast_to(b, full) for _, _, b in parts], axis=1)
        keep = (rows >= 0) & (cols >= 0)
        self.rows.append(rows[keep])
        self.cols.append(cols[keep])
        self.values.append(values[keep])

    def matrix(self) -> sparse.csr_matrix:
        if not self.rows:
            return sparse.csr_matrix((self.n, self.n))
        return sparse.csr_matrix(
            (np.concatenate(self.values), (np.concatenate(self.rows), np.concatenate(self.cols))),
            shape=(self.n, self.n))


def _scatter_elements(vector, parts) -> None:
    """Add to `vector` per element: parts (rows, values), each elements x 4, in this order."""
    rows = np.stack([r for r, _ in parts], axis=1).ravel()
    values = np.stack([v for _, v in parts], axis=1).ravel()
    keep = rows >= 0
    np.add.at(vector, rows[keep], values[keep])     # in order, repeats summed one by one
