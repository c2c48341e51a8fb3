"""
The finite-difference beam model: compiled once, stepped many times.

`FDModel` (a base.ArmModel) holds everything that stays fixed while the
time step does: the mass, stiffness and coupling of the discrete beam, the
LU factors of the step matrix at rest, and the coupling components of the
effects that are on; it is never written after compile.  `FDState` is the
per-run part: two time levels of the hub angle and of the beam's unknowns,
and the factors at the spin the state last refactored at (with centrifugal
stiffening the step matrix depends on the spin).  Stepping costs one
banded solve, O(N).

The time scheme is the thesis's (chapter 5, Appendix A) generalised by one weight: the
stiffness term is taken as K (beta x^{j+1} + (1 - 2 beta) x^j + beta x^{j-1}).
beta = 1/2 is the thesis's average of the new and old levels; beta = 1/4
(trapezoidal, Newmark's average acceleration) has 2.5 times less phase
error for the same step and is our default.  Both are unconditionally
stable for the beam alone.

The discrete equations come from a discrete Lagrangian, so the effects a
scene switches on (`Effects`) enter as matrices assembled at compile time
(extension as an `AxialCoupling` component), and an effect that is off
adds nothing to a step:

    M x'' + K x + thetadot^2 S x + b theta'' = f(x, x', thetadot, theta'')
    tau = d/dt [ (J - x.S x + 2 c.u) thetadot + b.x' + sum m (u v' - v u') ]

M: mass (with rotary inertia and payload), K: bending (and axial) stiffness,
S: spin operator (centrifugal softening -M_s, plus the stiffening K_g),
b: how the hub's acceleration loads the beam, f: the Coriolis and axial
coupling terms of the extension model, taken at the present level.

Everything is nondimensional (thesis eq. 3.2): x in units of L, time in units of
L/c, torque in units of A E L.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
import math

from flexbeam_sim.model.banded import Banded
from flexbeam_sim.model.base import ArmModel
from flexbeam_sim.model.base import ArmState
from flexbeam_sim.model.base import BeamMotion
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.grid import Grid
from flexbeam_sim.model.grid import make_grid
from flexbeam_sim.model.params import NondimensionalBeam
import numpy as np
from scipy import sparse

THESIS_BETA = 0.5
TRAPEZOIDAL_BETA = 0.25
# With stiffening the step matrix depends on the spin rate; the change of
# thetadot^2 since it was factored is taken explicitly.  At high spin the
# first mode's net stiffness (flap^2 - spin^2) is a small difference of
# large terms, so that remainder is measured against it: the matrix is
# refactored once thetadot^2 has moved by more than this fraction of the
# net stiffness of the lowest mode.  A hub rocking about rest stays far
# below it and never refactors.
SPIN_REFACTOR_TOLERANCE = 0.02
# A rate held from one step to the next (to this fraction of thetadot^2 or
# of the net stiffness) has settled: the matrix is then refactored at it,
# so a held rate runs with the matrix of that rate, whatever the history.
SPIN_SETTLED = 1e-9


def scheme_frequency(stiffness_frequency: float, time_step: float, beta: float,
                     explicit_spin: float = 0.0) -> float:
    """
    Frequency at which the time scheme rings a mode of the discrete beam.

    For a mode of stiffness frequency w (K phi = w^2 M phi, spin terms held
    implicitly included) with an explicit spin term -rate^2 at the present
    level, the three-level recursion oscillates at acos(c)/h with
    c = (2 - (1 - 2 beta) w^2 h^2 + rate^2 h^2) / (2 + 2 beta w^2 h^2);
    0 where it does not oscillate.
    """
    h2 = time_step * time_step
    w2 = stiffness_frequency * stiffness_frequency
    c = ((2.0 - (1.0 - 2.0 * beta) * w2 * h2 + explicit_spin ** 2 * h2)
         / (2.0 + 2.0 * beta * w2 * h2))
    return math.acos(c) / time_step if -1.0 < c < 1.0 else 0.0


@dataclass(kw_only=True)
class FDState(ArmState):
    """
    The per-run data of an FD model.

    Two time levels of the hub angle and of the beam's unknowns (deflection,
    then the axial unknowns when the model has extension), and the step
    matrix's factors at the spin they were taken at.
    """

    v: np.ndarray
    v_prev: np.ndarray
    factors: '_StepOperators'
    spin2_behind: float = 0.0    # thetadot^2 of the last step: has the rate settled?

    def copy(self) -> 'FDState':
        # the factors are never written, only replaced: sharing them is safe
        return replace(self, v=self.v.copy(), v_prev=self.v_prev.copy())


@dataclass(frozen=True)
class _StepOperators:
    """What depends on the spin rate the step matrix was factored at."""

    spin2: float
    lu: object
    now: Banded       # multiplies x^j on the right side
    prev: Banded      # multiplies x^{j-1}
    border: np.ndarray  # A^-1 b / dt^2, for torque mode
    net_stiffness: float = 0.0   # lowest eigenvalue of K + spin2 S (with stiffening)
    lowest_shape: np.ndarray | None = None   # its mode shape, to start the next estimate


@dataclass(frozen=True)
class AxialCoupling:
    """
    Extension as a compiled component: the axial unknowns' coupling to bending.

    With extension the hub's motion couples to the beam through the shape
    (e = m u on the v rows, -m v on the u rows), the Coriolis terms couple
    u and v, and the spin pulls on the axial unknowns.  A model without
    extension has no such component, so none of this runs in its steps.
    """

    translational: np.ndarray     # dx * cell weights of v
    centrifugal_load: np.ndarray  # c = M_u (r0 + x)
    n_bending: int                # x[:n_bending] is v, x[n_bending:] is u

    def hub_column(self, x) -> np.ndarray:
        """
        Give e, what the shape adds to the beam rows' coefficient of theta''.

        u nodes 2..N sit where the v unknowns are; u node 1 has v = 0.
        """
        nb = self.n_bending
        e = np.zeros_like(x)
        e[:nb] = self.translational[:nb] * x[nb + 1:]
        e[nb + 1:] = -self.translational[:nb] * x[:nb]
        return e

    def beam_load(self, state, time_step, spin2, rate) -> np.ndarray:
        """Give the Coriolis terms between u and v and the spin's pull on u."""
        x_rate = (state.v - state.v_prev) / time_step
        # -2 thetadot u' on the v rows, +2 thetadot v' on the u rows
        load = -2.0 * rate * self.hub_column(x_rate)
        load[self.n_bending:] += spin2 * self.centrifugal_load
        return load

    def inertia(self, x) -> float:
        """Give 2 c.u, what the extension adds to the hub's inertia."""
        return 2.0 * float(self.centrifugal_load @ x[self.n_bending:])

    def spin_product(self, x_rate) -> float:
        """Give c.u_rate, what the extension adds to the gyroscopic torque / 2 thetadot."""
        return float(self.centrifugal_load @ x_rate[self.n_bending:])

    def kinetic(self, x_mid, x_rate, rate) -> float:
        return rate * float(self.hub_column(x_mid) @ x_rate)

    def tip_extension(self, x) -> float:
        u = x[self.n_bending:]
        return float(1.5 * u[-1] - 0.5 * u[-2])     # to x = 1, where u' = 0


def _consistent_quadrature(spin_quadrature: Banded, x, spin_x) -> np.ndarray:
    """
    Give (-S) x for the torque rule consistent with the discrete mass.

    That is -spin_x itself, so one product serves the step and the torque.
    """
    return -spin_x


def _simpson_quadrature(spin_quadrature: Banded, x, spin_x) -> np.ndarray:
    """Give (-S) x as the thesis's Simpson torque quadrature sees it."""
    return spin_quadrature.matvec(x)


TORQUE_RULES = {'mass': _consistent_quadrature, 'simpson': _simpson_quadrature}


@dataclass(frozen=True)
class FDModel(ArmModel):
    """A compiled finite-difference model (base.ArmModel), never written after compile."""

    beam: NondimensionalBeam
    grid: Grid
    time_step: float
    beta: float
    torque_rule: str                  # "mass" (consistent) or "simpson" (thesis)
    effects: Effects
    mass: Banded = field(repr=False)
    stiffness: Banded = field(repr=False)
    spin: Banded = field(repr=False)          # S: thetadot^2 S x in the equations
    damping: Banded | None = field(repr=False)
    coupling: np.ndarray = field(repr=False)  # b
    hub_coupling: np.ndarray = field(repr=False)  # b as the torque quadrature sees it
    spin_quadrature: Banded = field(repr=False)   # -S as the torque quadrature sees it
    rigid_inertia: float = 0.0        # J: hub + undeformed beam (+ payload)
    n_bending: int = 0                # x[:n_bending] is v, x[n_bending:] is u
    # the coupling components of the effects that are on (AxialCoupling with extension)
    couplings: tuple = ()
    # (-S) x as the torque rule sees it, chosen from TORQUE_RULES at compile time
    quadrature: object = field(default=_consistent_quadrature, repr=False)
    # the factors at rest: every state starts with them
    rest_factors: _StepOperators | None = field(default=None, repr=False)

    @classmethod
    def build(cls, beam: NondimensionalBeam, grid_points: int, time_step: float, *,
              closure: str = 'published', reading: str = 'staggered',
              beta: float = TRAPEZOIDAL_BETA, torque_rule: str = 'mass',
              effects: Effects = SIMPLE_FLEXURE) -> 'FDModel':
        if not (isinstance(time_step, (int, float)) and np.isfinite(time_step) and time_step > 0):
            raise ValueError(f'time_step must be positive and finite, got {time_step!r}')
        if not 0.25 <= beta <= 0.5:
            raise ValueError(f'beta must be in [1/4, 1/2] for unconditional stability, got {beta}')
        if torque_rule not in TORQUE_RULES:
            raise ValueError(f"torque_rule must be 'mass' or 'simpson', got {torque_rule!r}")
        grid = make_grid(grid_points, closure, reading)
        simpson_grid = (grid.closure, grid.reading, grid_points % 2) == ('published', 'nodal', 0)
        if torque_rule == 'simpson' and not simpson_grid:
            raise ValueError("Simpson's torque rule needs the published nodal grid with even N")
        if torque_rule == 'simpson' and effects != SIMPLE_FLEXURE:
            raise ValueError("the thesis's scheme models simple flexure only; "
                             "use method 'fd-staggered' for other effects")
        if effects.extension and (grid.closure, grid.reading) != ('published', 'staggered'):
            raise ValueError("extension needs the staggered grid of method 'fd-staggered'")
        parts = _assemble(beam, grid, effects)
        if torque_rule == 'simpson':
            dx = grid.dx
            nodes = np.arange(2, grid_points + 1)
            weight = np.where(nodes % 2 == 1, 4.0, 2.0)
            weight[-1] = 1.0
            simpson = dx / 3.0 * weight
            parts['rigid'] = beam.rigid_inertia       # the thesis's program: exact
            parts['hub_coupling'] = simpson * (beam.hub_radius + grid.position)
            parts['spin_quadrature'] = Banded.diagonal(simpson)
        damping = None
        if effects.damping > 0.0:
            damping = parts['bending'].scaled(effects.damping)
        couplings = ()
        if effects.extension:
            couplings = (AxialCoupling(grid.dx * grid.mass_weight, parts['centrifugal_load'],
                                       parts['n_bending']),)
        model = cls(beam=beam, grid=grid, time_step=float(time_step), beta=beta,
                    torque_rule=torque_rule, effects=effects, mass=parts['mass'],
                    stiffness=parts['stiffness'], spin=parts['spin'], damping=damping,
                    coupling=parts['coupling'], hub_coupling=parts['hub_coupling'],
                    spin_quadrature=parts['spin_quadrature'], rigid_inertia=parts['rigid'],
                    n_bending=parts['n_bending'], couplings=couplings,
                    quadrature=TORQUE_RULES[torque_rule])
        rest = model._factor(0.0)
        if effects.centrifugal_stiffening:
            # the first mode at rest by inverse iteration from a uniform shape:
            # the next eigenvalue is forty times larger, so a few steps converge
            start = replace(rest, lowest_shape=np.ones(model.mass.n))
            for _ in range(4):
                start = model._refactor(0.0, start, floor=0.0)
            rest = replace(rest, net_stiffness=start.net_stiffness,
                           lowest_shape=start.lowest_shape)
        return replace(model, rest_factors=rest)

    # -- compile-time pieces ----------------------------------------------------------
    def _factor(self, spin2: float) -> _StepOperators:
        dt, beta = self.time_step, self.beta
        stiffness = self.stiffness + self.spin.scaled(spin2) if spin2 else self.stiffness
        step = self.mass.scaled(1.0 / dt ** 2) + stiffness.scaled(beta)
        now = self.mass.scaled(2.0 / dt ** 2) - stiffness.scaled(1.0 - 2.0 * beta)
        prev = self.mass.scaled(-1.0 / dt ** 2) - stiffness.scaled(beta)
        if self.damping is not None:
            damping = self._padded(self.damping).scaled(0.5 / dt)
            step = step + damping
            prev = prev + damping
        lu = step.factor()
        return _StepOperators(spin2, lu, now, prev, lu.solve(self.coupling / dt ** 2))

    def _padded(self, matrix: Banded) -> Banded:
        """Pad a bending-only matrix to the full vector of unknowns."""
        n = self.mass.n
        if matrix.n == n:
            return matrix
        # the bending block is the top-left one: pad every diagonal at its end
        return Banded(n, {k: np.concatenate([d, np.zeros(n - matrix.n)])
                          for k, d in matrix.diagonals.items()})

    def _operators(self, state: FDState, spin2: float) -> _StepOperators:
        """Give the state's factors, refactored into it when the spin has moved."""
        ops = state.factors
        if self.effects.centrifugal_stiffening:
            net = ops.net_stiffness
            moved = abs(spin2 - ops.spin2)
            settled = SPIN_SETTLED * max(spin2, net)
            if moved > SPIN_REFACTOR_TOLERANCE * net or (
                    moved > settled and abs(spin2 - state.spin2_behind) <= settled):
                ops = self._refactor(spin2, ops)
                state.factors = ops
            state.spin2_behind = spin2
        return ops

    def _refactor(self, spin2: float, old: _StepOperators, floor: float | None = None
                  ) -> _StepOperators:
        """
        Factor at spin2, with the lowest mode's net stiffness there.

        One step of inverse iteration on K + spin2 S from the shape of the
        last refactor, then its Rayleigh quotient: the spin moves little
        between refactors and the lowest eigenvalue is well separated from
        the next, so the estimate is far better than the tolerance it sets.
        """
        ops = self._factor(spin2)
        try:
            shape = (self.stiffness + self.spin.scaled(spin2)).factor().solve(
                self.mass.matvec(old.lowest_shape))
        except np.linalg.LinAlgError:     # a spin that buckles the beam: no net stiffness
            shape, net = old.lowest_shape, 0.0
        else:
            shape /= math.sqrt(float(shape @ self.mass.matvec(shape)))
            net = float(shape @ self.stiffness.matvec(shape)) \
                + spin2 * float(shape @ self.spin.matvec(shape))
        # a floor at a small part of the rest value: the threshold never vanishes
        if floor is None:
            floor = SPIN_REFACTOR_TOLERANCE * self.rest_factors.net_stiffness
        net = max(net, floor)
        return replace(ops, net_stiffness=net, lowest_shape=shape)

    # -- state ---------------------------------------------------------------
    @property
    def unknowns(self) -> int:
        return self.mass.n

    def initial_state(self, theta: float = 0.0) -> FDState:
        n = self.mass.n
        return FDState(theta, theta, v=np.zeros(n), v_prev=np.zeros(n), factors=self.rest_factors)

    def resumed_state(self, theta: float, rate: float, torque: float,
                      motion: BeamMotion | None = None) -> FDState:
        """
        Give a state at hub angle theta turning at rate.

        The bending follows `motion` (another model's, sampled at this
        grid's nodes); the axial unknowns start at rest.
        """
        n, nb = self.mass.n, self.n_bending
        v, v_prev = np.zeros(n), np.zeros(n)
        if motion is not None:
            # the two levels about the motion's instant: the half level the energy is
            # measured at keeps the motion's shape and rate, whatever the time step
            deflection, deflection_rate = motion.at(self.grid.position)
            v[:nb] = v_prev[:nb] = deflection
            beam_rate = np.zeros(n)
            beam_rate[:nb] = deflection_rate
            share = (self.beta - 0.25) * self.time_step ** 2
            if share:
                # this scheme's energy counts the rate in the mass M + share K: a mode the
                # step cannot resolve would carry its energy multiplied by (w dt)^2 / 4
                beam_rate = (self.mass + self.stiffness.scaled(share)).factor().solve(
                    self.mass.matvec(beam_rate))
            v += 0.5 * self.time_step * beam_rate
            v_prev -= 0.5 * self.time_step * beam_rate
        return FDState(theta, theta - rate * self.time_step, 0, torque, v=v, v_prev=v_prev,
                       factors=self.rest_factors)

    # -- stepping --------------------------------------------------------------
    def _beam_rhs(self, ops: _StepOperators, state: FDState, spin2: float, rate: float,
                  spin_v: np.ndarray) -> np.ndarray:
        """Right side of the step without the hub's acceleration; spin_v = S x^j."""
        rhs = ops.now.matvec(state.v) + ops.prev.matvec(state.v_prev)
        rhs -= (spin2 - ops.spin2) * spin_v
        for coupling in self.couplings:
            rhs += coupling.beam_load(state, self.time_step, spin2, rate)
        return rhs

    def _hub_column(self, x) -> np.ndarray:
        """Give the shape's part of the beam rows' coefficient of theta'' (0 if none)."""
        column = 0.0
        for coupling in self.couplings:
            column = column + coupling.hub_column(x)
        return column

    def step_angle(self, state: FDState, theta_next: float) -> float:
        """
        Advance with the hub angle prescribed at the next level.

        Returns the hub torque at the present level (what the motor must
        deliver), which needs the next level to form x''.
        """
        dt = self.time_step
        rate_behind = (state.theta - state.theta_prev) / dt
        rate_ahead = (theta_next - state.theta) / dt
        accel = (rate_ahead - rate_behind) / dt
        spin2 = rate_behind * rate_ahead
        ops = self._operators(state, spin2)
        rate = 0.5 * (rate_behind + rate_ahead)
        spin_v = self.spin.matvec(state.v)
        rhs = self._beam_rhs(ops, state, spin2, rate, spin_v)
        shape_column = self._hub_column(state.v)
        if accel:
            rhs -= accel * (self.coupling + shape_column)
        v_next = ops.lu.solve(rhs)
        quadrature = self.quadrature(self.spin_quadrature, state.v, spin_v)
        torque = self._torque(state, v_next, theta_next, accel, quadrature, shape_column)
        self._advance(state, theta_next, v_next, torque)
        return torque

    def torque_rate(self, state: FDState, theta_next: float) -> float:
        """Give the hub rate at the level of step_angle's torque (the central one)."""
        return (theta_next - state.theta_prev) / (2.0 * self.time_step)

    def step_torque(self, state: FDState, torque: float) -> float:
        """Advance with the hub torque given at the present level (see _bordered)."""
        theta_next, _, y, z = self._bordered(state, torque)
        self._advance(state, theta_next, y - z * theta_next, torque)
        return torque

    def step_torque_with(self, state: FDState, torque: float, hub) -> float:
        """
        Advance as step_torque, with a law at the hub (friction, hub.py).

        `hub(state, theta_free, compliance)` returns the hub angle at the next
        level and the torque the law adds: theta_free is the next angle under
        `torque` alone and compliance is d theta_next / d torque in this step,
        so an implicit law is solved exactly on the bordered row.
        """
        theta_free, compliance, y, z = self._bordered(state, torque)
        theta_next, _ = hub(state, theta_free, compliance)
        self._advance(state, theta_next, y - z * theta_next, torque)
        return torque

    def _bordered(self, state: FDState, torque: float):
        """
        Solve the hub row for the next angle under `torque`, hub and beam together.

        A light hub stays stable at any step.  Returns the next angle, its
        compliance (d theta_next / d torque) and y, z with the next beam
        unknowns y - z theta_next.

        theta'' and x'' enter both the hub equation and the beam equations;
        the bordered system is solved with the factors of the beam matrix and
        the precomputed A^-1 b, one banded solve.  The spin and coupling
        terms use the rate (and acceleration) of the step behind: taking the
        unknown rate ahead into them couples the new angle to the deflection
        and, with a light hub, drives the bordered system's pivot through zero.
        """
        dt = self.time_step
        rate_behind = (state.theta - state.theta_prev) / dt
        spin2 = rate_behind * rate_behind
        ops = self._operators(state, spin2)
        spin_v = self.spin.matvec(state.v)
        quadrature = self.quadrature(self.spin_quadrature, state.v, spin_v)
        inertia = self._inertia(state.v, quadrature)
        column, q, z = self.coupling, self.hub_coupling, ops.border
        for coupling in self.couplings:
            shape_column = coupling.hub_column(state.v)
            column = column + shape_column
            q = q + shape_column
            z = z + ops.lu.solve(shape_column / dt ** 2)
        rhs = self._beam_rhs(ops, state, spin2, rate_behind, spin_v)
        rhs += column * (2.0 * state.theta - state.theta_prev) / dt ** 2
        y = ops.lu.solve(rhs)
        x_rate = (state.v - state.v_prev) / dt
        gyro = 2.0 * rate_behind * self._spin_product(quadrature, x_rate)
        hub_rhs = (torque - gyro
                   + inertia * (2.0 * state.theta - state.theta_prev) / dt ** 2
                   + float(q @ (2.0 * state.v - state.v_prev)) / dt ** 2)
        pivot = (inertia - float(q @ z)) / dt ** 2
        return (hub_rhs - float(q @ y) / dt ** 2) / pivot, 1.0 / pivot, y, z

    def _inertia(self, x, quadrature) -> float:
        """Hub inertia at the present shape: J + x.(-S)x (+ 2 c.u with extension)."""
        inertia = self.rigid_inertia + float(x @ quadrature)
        for coupling in self.couplings:
            inertia += coupling.inertia(x)
        return inertia

    def _spin_product(self, quadrature, x_rate) -> float:
        """X_rate.(-S)x (+ c.u_rate with extension): the gyroscopic torque / 2 thetadot."""
        product = float(x_rate @ quadrature)
        for coupling in self.couplings:
            product += coupling.spin_product(x_rate)
        return product

    def _torque(self, state: FDState, v_next, theta_next, accel, quadrature,
                shape_column) -> float:
        dt = self.time_step
        x_accel = (v_next - 2.0 * state.v + state.v_prev) / dt ** 2
        x_rate = (v_next - state.v_prev) / (2.0 * dt)
        rate = (theta_next - state.theta_prev) / (2.0 * dt)
        q = self.hub_coupling + shape_column
        return (self._inertia(state.v, quadrature) * accel
                + 2.0 * rate * self._spin_product(quadrature, x_rate) + float(q @ x_accel))

    @staticmethod
    def _advance(state: FDState, theta_next, v_next, torque) -> None:
        state.theta_prev, state.theta = state.theta, theta_next
        state.v_prev, state.v = state.v, v_next
        state.step += 1
        state.torque = torque

    # -- outputs ---------------------------------------------------------------
    def deflection(self, state: FDState) -> np.ndarray:
        """Return the bending unknowns v (the axial ones follow them in the state)."""
        return state.v[: self.n_bending]

    def tip_deflection(self, state: FDState) -> float:
        return float(self.grid.tip @ state.v[: self.n_bending])

    def tip_extension(self, state: FDState) -> float:
        """Axial displacement of the tip (0 without extension)."""
        return sum((c.tip_extension(state.v) for c in self.couplings), 0.0)

    def root_moment(self, state: FDState) -> float:
        """Bending moment at the clamp, I* v''(0) (units of A E L)."""
        return self.beam.slenderness * float(self.grid.root_curvature @ state.v[: self.n_bending])

    def rate(self, state: FDState) -> float:
        """Hub rate of the step just taken."""
        return (state.theta - state.theta_prev) / self.time_step

    def time(self, state: FDState) -> float:
        return state.step * self.time_step

    def energy(self, state: FDState) -> float:
        """
        Return the discrete kinetic plus strain energy at the half level.

        The half level lies between the state's two levels; the energy is changed
        only by the hub's work and by damping.
        """
        dt = self.time_step
        rate = (state.theta - state.theta_prev) / dt
        x_rate = (state.v - state.v_prev) / dt
        x_mid = 0.5 * (state.v + state.v_prev)
        quadrature = self.quadrature(self.spin_quadrature, x_mid, self.spin.matvec(x_mid))
        kinetic = 0.5 * self._inertia(x_mid, quadrature) * rate ** 2 \
            + rate * float(self.hub_coupling @ x_rate) \
            + 0.5 * float(x_rate @ self.mass.matvec(x_rate))
        for coupling in self.couplings:
            kinetic += coupling.kinetic(x_mid, x_rate, rate)
        dx = state.v - state.v_prev
        strain = 0.5 * float(x_mid @ self.stiffness.matvec(x_mid)) \
            + 0.5 * (self.beta - 0.25) * float(dx @ self.stiffness.matvec(dx))
        return kinetic + strain

    def beam_motion(self, state: FDState) -> BeamMotion:
        """
        Return deflection and rate along the beam.

        At the clamp, the clamp-side fixed nodes, the unknowns and the tip.
        """
        g = self.grid
        fixed = np.zeros(len(g.fixed_position))
        bend = state.v[: self.n_bending]
        bend_rate = (bend - state.v_prev[: self.n_bending]) / self.time_step
        x = np.concatenate([[0.0], g.fixed_position, g.position, [1.0]])
        order = np.argsort(x, kind='stable')

        def along(values):
            return np.concatenate([[0.0], fixed, values, [g.tip @ values]])[order]
        # the rate is the step behind's, half a step older than the deflection
        return BeamMotion(x[order], along(bend), along(bend_rate), lag=0.5 * self.time_step)

    def is_finite(self, state: FDState) -> bool:
        return bool(np.all(np.isfinite(state.v)) and np.isfinite(state.theta))

    def flat_state(self, state: FDState) -> np.ndarray:
        """Give the beam's two levels as one vector (x^j, then x^{j-1})."""
        return np.concatenate([state.v, state.v_prev])

    def set_flat_state(self, state: FDState, y: np.ndarray) -> None:
        n = self.mass.n
        state.v, state.v_prev = y[:n].copy(), y[n:].copy()

    def tip_row(self) -> np.ndarray:
        """Give the row that reads the tip deflection off `flat_state`."""
        row = np.zeros(2 * self.mass.n)
        row[: self.n_bending] = self.grid.tip
        return row

    def momentum_form(self, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """
        (Q, l): the discrete hub momentum P(y) = y.Q y + l.y at a held `rate`.

        y = (v, v_prev) is `flat_state`.  At a held rate the step's torque
        (`_torque`, at the middle level) times the step is P(y_next) - P(y):
        its spin, coupling and Coriolis parts are central differences that
        telescope, P = r v.W v_prev + c.(u + u_prev) r + b.(v - v_prev)/dt
        + v.E v_prev/dt (W = -S as the torque rule sees it, symmetric; E
        the extension's antisymmetric shape column), so the torque summed
        over a held stretch needs its two ends only.
        """
        n, dt = self.mass.n, self.time_step
        eye = np.eye(n)
        spin = self.quadrature(self.spin_quadrature, eye, self.spin.to_dense())
        q = np.zeros((2 * n, 2 * n))
        q[:n, n:] = rate * spin
        linear = np.concatenate([self.hub_coupling, -self.hub_coupling]) / dt
        for coupling in self.couplings:
            q[:n, n:] += np.column_stack([coupling.hub_column(e) for e in eye]) / dt
            pull = np.zeros(n)
            pull[coupling.n_bending:] = rate * coupling.centrifugal_load
            linear += np.concatenate([pull, pull])
        return q, linear

    # -- frequencies -------------------------------------------------------------
    def natural_frequencies(self, count: int, spin: float = 0.0, hub: str = 'clamped'
                            ) -> np.ndarray:
        return self.modes(count, spin, hub)[0]

    def modes(self, count: int, spin: float = 0.0, hub: str = 'clamped'):
        """
        Return natural frequencies and mass-normalised shapes of the discrete beam.

        The hub is held at the constant rate `spin`: K + spin^2 S; with
        hub='free' it turns freely about that rate (`lowest_free_hub_modes`).
        """
        count = min(count, self.mass.n)
        stiffness = self.stiffness + self.spin.scaled(spin ** 2) if spin else self.stiffness
        if check_hub(hub) == 'free':
            w2, shapes = lowest_free_hub_modes(stiffness, self.mass, self.coupling,
                                               self.rigid_inertia, count)
        else:
            w2, shapes = lowest_modes(stiffness, self.mass, count)
        return np.sqrt(np.maximum(w2, 0.0)), shapes     # 0 for a mode the spin has made unstable

    def mode_amplitudes(self, state: FDState, count: int) -> np.ndarray:
        """
        Return the free-vibration amplitude of each of the first discrete modes.

        The amplitude is sqrt(q^2 + (q'/w)^2), from the state's two levels
        (meaningful once the hub is at rest).
        """
        frequency, shapes = self.modes(count)
        v_mid = 0.5 * (state.v + state.v_prev)
        v_rate = (state.v - state.v_prev) / self.time_step
        q = shapes.T @ self.mass.matvec(v_mid)
        qd = shapes.T @ self.mass.matvec(v_rate)
        return np.hypot(q, qd / frequency)

    def step_frequency(self, mode: int, spin: float = 0.0) -> float:
        """
        Return the mode's frequency at the held rate, shifted as the time scheme shifts it.

        With stiffening the spin terms sit in the step matrix (factored at
        the held rate); without, the spin's softening is taken at the
        present level, explicitly.
        """
        frequencies = self.step_frequencies(mode, spin)
        if mode > len(frequencies):
            raise ValueError(f'mode {mode} does not exist on a grid of {self.grid.cells} cells')
        return float(frequencies[mode - 1])

    def step_frequencies(self, count: int, spin: float = 0.0) -> np.ndarray:
        explicit = 0.0 if self.effects.centrifugal_stiffening else spin
        return np.array([scheme_frequency(math.sqrt(max(float(w) ** 2 + explicit ** 2, 0.0)),
                                          self.time_step, self.beta, explicit)
                         for w in self.natural_frequencies(count, spin)])


def lowest_modes(stiffness: Banded, mass: Banded, count: int):
    """
    Give the lowest `count` eigenpairs of stiffness x = w2 mass x, shapes mass-normalised.

    A few modes of a large grid by sparse shift-invert about 0 (O(N) per
    iteration); all of them, small grids, or an indefinite stiffness (a
    spin that has made a mode unstable) by the dense solver.
    """
    from scipy.linalg import eigh
    n = mass.n
    if n > 60 and count <= n // 4:
        from scipy.sparse import diags
        from scipy.sparse.linalg import eigsh

        def sparse(matrix):
            offsets = sorted(matrix.diagonals)
            return diags([matrix.diagonals[k] for k in offsets], offsets, shape=(n, n)).tocsc()
        try:
            # a fixed start vector: ARPACK's random one would make two runs differ
            # at round-off, and resimulation must repeat a run bit for bit
            w2, shapes = eigsh(sparse(stiffness), k=count, M=sparse(mass), sigma=0.0,
                               which='LM', v0=np.ones(n))
        except (RuntimeError, ValueError):
            w2 = None
        if w2 is not None and np.all(w2 > 0.0):
            order = np.argsort(w2)
            shapes = shapes[:, order]
            norms = np.sqrt(np.einsum('ij,ij->j', shapes, sparse(mass) @ shapes))
            return w2[order], shapes / norms
    return eigh(stiffness.to_dense(), mass.to_dense(), subset_by_index=(0, count - 1))


HUBS = ('clamped', 'free')      # the hub of a model's modes: held at its rate, or turning freely


def check_hub(hub: str) -> str:
    if hub not in HUBS:
        raise ValueError(f"hub must be one of {', '.join(HUBS)}, got {hub!r}")
    return hub


def lowest_free_hub_modes(stiffness: Banded, mass: Banded, coupling: np.ndarray,
                          inertia: float, count: int):
    """
    Give the lowest `count` elastic eigenpairs with the hub free, shapes mass-normalised.

    The hub row J theta'' + b.x'' = 0 (linearised about a steady rate, the
    beam undeformed) eliminates theta'': K x = w2 (M - b b^T / J) x, the
    mass less what the free hub gives way by (positive definite: it is the
    Schur complement of the whole arm's mass).  The rigid rotation is not
    among them.  Sparse shift-invert about 0 with the rank-one mass as an
    operator for a few modes of a large grid, else dense.
    """
    from scipy.linalg import eigh
    n = mass.n

    def free_mass(x):
        return mass.matvec(x) - np.multiply.outer(coupling, coupling @ x) / inertia
    if n > 60 and count <= n // 4:
        from scipy.sparse.linalg import eigsh
        from scipy.sparse.linalg import LinearOperator
        lu = stiffness.factor()
        try:
            w2, shapes = eigsh(stiffness.sparse(), k=count,
                               M=LinearOperator((n, n), matvec=free_mass, dtype=float),
                               sigma=0.0, which='LM', v0=np.ones(n),
                               OPinv=LinearOperator((n, n), matvec=lu.solve, dtype=float))
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            w2 = None
        if w2 is not None and np.all(w2 > 0.0):
            order = np.argsort(w2)
            shapes = shapes[:, order]
            norms = np.sqrt(np.einsum('ij,ij->j', shapes, free_mass(shapes)))
            return w2[order], shapes / norms
    return eigh(stiffness.to_dense(), free_mass(np.eye(n)), subset_by_index=(0, count - 1))


def _assemble(beam: NondimensionalBeam, grid: Grid, effects: Effects) -> dict:
    """Mass, stiffness, spin operator and couplings of the discrete Lagrangian."""
    dx, n = grid.dx, grid.size
    r0, slender = beam.hub_radius, beam.slenderness
    x = r0 + grid.position
    translational = Banded.diagonal(dx * grid.mass_weight)
    bending = grid.stencil.scaled(slender / dx ** 3)
    mass, spin_mass = translational, translational
    coupling = translational.matvec(x)
    fixed = dx * grid.fixed_weight
    rigid = beam.hub_inertia + float(np.sum(dx * grid.mass_weight * x ** 2)
                                     + np.sum(fixed * (r0 + grid.fixed_position) ** 2))
    slope, face_length, face_position = _slopes(grid)
    if effects.rotary_inertia:
        # 1/2 I* int (v' + thetadot)^2: mass, coupling; the thesis's form adds
        # (thetadot v')^2 to the spin
        gram = _gram(slope, slender * face_length)
        mass = mass + gram
        if effects.rotary_inertia_form == 'thesis':
            spin_mass = spin_mass + gram
        coupling = coupling + slender * (slope.T @ face_length)
        rigid += slender * float(np.sum(face_length))
    if effects.has_payload:
        tip = grid.tip
        tip_slope = np.zeros(n)
        tip_slope[-2:] = (-1.0 / dx, 1.0 / dx)
        mu, j = effects.payload_mass, effects.payload_inertia
        mass = mass + Banded.from_sparse(mu * _outer(tip) + j * _outer(tip_slope))
        spin_mass = spin_mass + Banded.from_sparse(mu * _outer(tip))
        coupling = coupling + mu * (r0 + 1.0) * tip + j * tip_slope
        rigid += mu * (r0 + 1.0) ** 2 + j
    spin = spin_mass.scaled(-1.0)
    if effects.centrifugal_stiffening:
        tension = r0 * (1.0 - face_position) + 0.5 * (1.0 - face_position ** 2) \
            + effects.payload_mass * (r0 + 1.0)
        spin = spin + _gram(slope, tension * face_length)
    parts = {'mass': mass, 'stiffness': bending, 'bending': bending, 'spin': spin,
             'coupling': coupling, 'rigid': rigid, 'n_bending': n, 'centrifugal_load': None}
    if effects.extension:
        parts.update(_with_axial(parts, grid, r0))
    parts['hub_coupling'] = parts['coupling']
    parts['spin_quadrature'] = parts['spin'].scaled(-1.0)
    return parts


def _slopes(grid: Grid):
    """
    Return the first differences between neighbouring nodes, their lengths and positions.

    The clamp-side fixed node is included; they serve as
    int f v'^2 dx ~ sum_faces length * f(face) * (slope @ v)^2.  The slope matrix
    is sparse (two entries a row): face 0 runs from the fixed node next to the clamp.
    """
    dx, n = grid.dx, grid.size
    slope = sparse.diags([np.full(n, 1.0 / dx), np.full(n - 1, -1.0 / dx)], [0, -1],
                         shape=(n, n), format='csr')
    first_face = 0.5 * (grid.fixed_position[-1] + grid.position[0])
    positions = np.concatenate([[first_face], 0.5 * (grid.position[1:] + grid.position[:-1])])
    lengths = np.full(n, dx)
    lengths[-1] += 1.0 - grid.position[-1]   # the last face stands for the beam out to the tip
    return slope, lengths, positions


def _gram(slope, weights) -> Banded:
    """Slope^T diag(weights) slope, banded: sum_faces weight * (slope @ v)^2."""
    return Banded.from_sparse(slope.T @ sparse.diags(weights) @ slope)


def _outer(vector):
    """Vector vector^T as a sparse matrix (the vectors here are nonzero at the tip only)."""
    column = sparse.csr_matrix(vector.reshape(-1, 1))
    return column @ column.T


def _with_axial(parts: dict, grid: Grid, r0: float) -> dict:
    """
    Append the axial unknowns.

    N cells centred at (i - 1/2) dx, u(0) = 0 by an odd mirror, u'(1) = 0 at the free face; EA u''
    is 1 in these units.
    """
    dx, nb = grid.dx, grid.size
    na = grid.cells
    centre = (np.arange(1, na + 1) - 0.5) * dx
    main = np.full(na, 1.0 / dx)
    main[0] = 2.0 / dx                                  # face at the clamp, half a cell away
    d = sparse.diags([main, np.full(na - 1, -1.0 / dx)], [0, -1], shape=(na, na), format='csr')
    lengths = np.concatenate([[0.5 * dx], np.full(na - 1, dx)])
    axial = _gram(d, lengths)
    axial_mass = Banded.diagonal(np.full(na, dx))

    def stack(a: Banded, b: Banded) -> Banded:
        n = a.n + b.n
        diags = {}
        for k in set(a.diagonals) | set(b.diagonals):
            size = n - abs(k)
            da = a.diagonals.get(k, np.zeros(a.n - abs(k)))
            db = b.diagonals.get(k, np.zeros(b.n - abs(k)))
            diags[k] = np.concatenate([da, np.zeros(size - len(da) - len(db)), db])
        return Banded(n, diags)

    load = axial_mass.matvec(r0 + centre)
    return {'mass': stack(parts['mass'], axial_mass),
            'stiffness': stack(parts['stiffness'], axial),
            'spin': stack(parts['spin'], axial_mass.scaled(-1.0)),
            'coupling': np.concatenate([parts['coupling'], np.zeros(na)]),
            'centrifugal_load': load, 'n_bending': nb}
