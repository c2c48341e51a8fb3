"""
The large-deflection effect: a geometrically exact (elastica) beam on the hub.

An inextensible Euler-Bernoulli beam whose section turns by the exact
angle phi(s) and whose centre line is placed exactly, in the hub frame,

    phi(s) = w'(s),   r(s) = (r0 + int_0^s cos phi, int_0^s sin phi),

with w the cubic Hermite interpolant of the SAME nodal unknowns (v, v') as
the linear Hermite model (model/hermite.py).  The strain energy is
1/2 EI int phi'^2 = 1/2 q.K q with the linear model's bending stiffness
(the curvature of the elastica is phi' = w'' exactly), so all the
nonlinearity is in the kinetic energy

    T = 1/2 int |r' + thetadot k x r|^2 + 1/2 I* int (thetadot + phi')^2 + payload + hub,

(time derivatives written '), evaluated by quadrature: 5 Gauss points per
element for the outer integrals, and for the position at each of them 5
Gauss points on the part of its element before it (the full elements
before it by their own 5 points).  The quadrature is part of the discrete
Lagrangian, so the semi-discrete system is exactly Lagrangian (its energy
is an invariant of its flow) and, linearised about the undeformed beam, it
is the linear model with centrifugal stiffening to the last digit: every
polynomial integrand of the linear terms is integrated exactly.

Stepping is the linear model's 2-stage Gauss-Legendre collocation on the
stage accelerations, solved by simplified Newton with the linear model's
stage factors as the iteration matrix (the nonlinearity is weak, so each
pass gains about as many digits as (deflection / L)^2 has); to
NEWTON_TOLERANCE.  The drives are the linear model's: a prescribed angle
holds the rate over each step, a rate change is an impulse that keeps the
beam's generalised momentum, and the torque drive adds the hub's angular
acceleration as one more unknown per stage.  Nothing here is affine in the
state, so `held_linear` is False and model/transition.py never takes a
product of it.  docs/numerics.md, "Large deflections".
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
import math

from flexbeam_sim.model.base import ArmModel
from flexbeam_sim.model.base import BeamMotion
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import large_deflection_refusal
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.gauss_legendre import A as STAGE_ROOT
from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.hermite import HermiteState
from flexbeam_sim.model.params import NondimensionalBeam
import numpy as np

# Gauss points on [0, 1]: OUTER per element (exact to degree 9), INNER on the part of
# an element before each outer point (exact to degree 5, the foreshortening phi^2):
# every integrand of the linear terms is a polynomial they integrate exactly
OUTER, INNER = 5, 3
_X, _W = np.polynomial.legendre.leggauss(OUTER)
_X, _W = 0.5 * (_X + 1.0), 0.5 * _W
_XI, _WI = np.polynomial.legendre.leggauss(INNER)
_XI, _WI = 0.5 * (_XI + 1.0), 0.5 * _WI
# the 2-stage Gauss-Legendre tableau
_R3 = math.sqrt(3.0)
TABLEAU = np.array([[0.25, 0.25 - _R3 / 6.0], [0.25 + _R3 / 6.0, 0.25]])
NODES = np.array([0.5 - _R3 / 6.0, 0.5 + _R3 / 6.0])
WEIGHTS = np.array([0.5, 0.5])
TABLEAU2 = TABLEAU @ TABLEAU
POSITION_WEIGHTS = WEIGHTS @ TABLEAU
# simplified Newton: stop when a pass changes the step's end by less than this share
# of the state's size (or stalls below STALL of it, at the residual's rounding); a step
# that has not converged in MAX_PASSES is not finite
NEWTON_TOLERANCE = 1e-13
MAX_PASSES = 60
STALL = 1e-10
# fixed-point passes of M(q) y = f by the undeformed mass (a rate jump's impulse)
MASS_PASSES = 60
_WARM = 'large_deflection_stages'     # a state's cache: the last step's stage accelerations
_WARM_JUMP = 'large_deflection_jump'  # and the last M(q)^-1 beta


def _eigen_split():
    """Give (t, s) with the tableau's stage system split by its complex eigenvalue STAGE_ROOT."""
    values, vectors = np.linalg.eig(TABLEAU.astype(complex))
    k = int(np.argmin(np.abs(values - STAGE_ROOT)))
    t = np.column_stack([vectors[:, k], vectors[:, k].conj()])
    return t[:, 0], np.linalg.inv(t)[0]


_T_COLUMN, _T_ROW = _eigen_split()


def _hermite_slopes(xi: np.ndarray, h: float) -> np.ndarray:
    """Give the x-derivative of the cubic Hermite shape functions at local xi: (4, len)."""
    return np.array([-6 * xi + 6 * xi ** 2, h * (1 - 4 * xi + 3 * xi ** 2),
                     6 * xi - 6 * xi ** 2, h * (-2 * xi + 3 * xi ** 2)]) / h


def _hermite_curvatures(xi: np.ndarray, h: float) -> np.ndarray:
    return np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h ** 2


@dataclass(frozen=True)
class _Points:
    """
    The quadrature points of every element, outer and inner, and their weights.

    Per element, OUTER outer points, then for each of them INNER inner points
    on [element start, that point], element-major: `reads` (points x n)
    gives phi at every point from the unknowns (the slope of the Hermite
    interpolant), `weight` (elements, points per element) in s.
    """

    reads: np.ndarray
    weight: np.ndarray


def _points(elements: int, dofs: np.ndarray, n: int) -> _Points:
    h = 1.0 / elements
    xi = np.concatenate([_X, (_X[:, None] * _XI[None, :]).ravel()])
    weight = np.concatenate([_W, (_X[:, None] * _WI[None, :]).ravel()]) * h
    slope = _hermite_slopes(xi, h).T                                  # (per element, 4)
    per = len(xi)
    reads = np.zeros((elements * per, n + 1))
    rows = np.arange(elements * per).reshape(elements, per)
    for k in range(4):
        np.add.at(reads, (rows, dofs[:, k][:, None]), slope[None, :, k])
    return _Points(np.ascontiguousarray(reads[:, :n]), np.broadcast_to(weight, (elements, per)))


@dataclass
class _Stage:
    """Everything a stage's residual and the hub's momentum need, at the outer points."""

    beam: np.ndarray         # beam rows' inertial forces (n,)
    hub: float               # the hub row's inertial torque
    momentum: float          # hub angular momentum
    kinetic: float           # kinetic energy of the beam and payload (hub's own left out)
    tip: np.ndarray          # tip position (2,)


@dataclass(frozen=True)
class LargeDeflectionModel(ArmModel):
    """A compiled geometrically exact beam: the linear Hermite model plus the exact kinematics."""

    linear: HermiteModel
    points: _Points = field(repr=False)
    element_dofs: np.ndarray = field(repr=False)    # (elements, 4), -1 where fixed
    hub_inertia: float = 0.0        # the hub's own inertia (the beam's is in T)
    time_step: float = 0.0

    held_linear = False      # no held step is affine in the state: never a product

    @classmethod
    def build(cls, beam: NondimensionalBeam, elements: int, time_step: float, *,
              effects: Effects = SIMPLE_FLEXURE) -> 'LargeDeflectionModel':
        """Compile the model of `elements` Hermite elements for steps of `time_step`."""
        refusal = large_deflection_refusal(effects)
        if refusal is not None:
            raise ValueError(refusal)
        linear = HermiteModel.build(beam, elements, time_step,
                                    effects=replace(effects, large_deflection=False))
        n = int(elements)
        v, s = linear.deflection_index, linear.slope_index
        va, sa = np.concatenate([[-1], v[:-1]]), np.concatenate([[-1], s[:-1]])
        dofs = np.stack([va, sa, v, s], axis=1)
        return cls(linear, _points(n, dofs, linear.n_bending), dofs, beam.hub_inertia,
                   float(time_step))

    # -- the exact kinematics ------------------------------------------------------------
    def _gather(self, q: np.ndarray) -> np.ndarray:
        """Give each element's (v_a, v'_a, v_b, v'_b): (elements, 4)."""
        padded = np.append(q, 0.0)
        return padded[self.element_dofs]

    def _inertial(self, q, p, acc, rate, hub_acc, velocity: bool = True,
                  outputs: bool = False) -> _Stage:
        """
        Give the inertial forces of the beam and payload at (q, q', q'', thetadot, theta'').

        Each argument may carry a leading axis of stages (rate and hub_acc
        then one per stage).  beam: int (dr/dq)^T a ds with the payload's
        and the rotary inertia's; hub: the torque those accelerations take,
        the hub's own inertia included; with `outputs` also the hub
        momentum, the kinetic energy and the tip's position.  velocity
        False leaves out every term of the velocities (q' and thetadot):
        the mass matrix's product with (q'', theta'').
        """
        pts, lin = self.points, self.linear
        eff = lin.effects
        r0 = lin.beam.hub_radius
        mu, jp = eff.payload_mass, eff.payload_inertia
        rot = lin.beam.slenderness if eff.rotary_inertia else 0.0
        q, p, acc = np.atleast_2d(q), np.atleast_2d(p), np.atleast_2d(acc)
        stages = len(q)
        rate = np.broadcast_to(np.asarray(rate, dtype=float), (stages,))[:, None, None]
        hub_acc = np.broadcast_to(np.asarray(hub_acc, dtype=float), (stages,))[:, None, None]
        elements, per = pts.weight.shape
        angles = (np.concatenate([q, p, acc]) @ pts.reads.T).reshape(3, stages, elements, per)
        phi, dphi, ddphi = angles
        c, s = np.cos(phi), np.sin(phi)
        w = pts.weight
        # the integrands of r, r', r'' at each point, weighted: (6, stages, elements, per)
        if velocity:
            dphi2 = dphi * dphi
            f = np.stack([c, s, -s * dphi, c * dphi, -s * ddphi - c * dphi2,
                          c * ddphi - s * dphi2]) * w
        else:
            f = np.stack([c, s, -s * ddphi, c * ddphi]) * w
        full = f[..., :OUTER].sum(axis=-1)                        # each element's integral
        before = np.cumsum(full, axis=-1) - full
        heads = before[..., None] + f[..., OUTER:].reshape(
            len(f), stages, elements, OUTER, INNER).sum(axis=-1)
        tips = full.sum(axis=-1)
        heads[0] += r0
        tips[0] += r0
        if velocity:
            r, rd, rdd = heads[0:2], heads[2:4], heads[4:6]
            r_tip, rd_tip, rdd_tip = tips[0:2], tips[2:4], tips[4:6]
        else:
            r, rdd = heads[0:2], heads[2:4]
            r_tip, rdd_tip = tips[0:2], tips[2:4]
        # the inertial acceleration in hub components, r'' + 2 w k x r' + w' k x r - w^2 r
        a = rdd + hub_acc * np.stack([-r[1], r[0]])
        a_tip = rdd_tip + hub_acc[:, 0, 0] * np.stack([-r_tip[1], r_tip[0]])
        if velocity:
            a = a + (2.0 * rate) * np.stack([-rd[1], rd[0]]) - (rate * rate) * r
            spin = rate[:, 0, 0]
            a_tip = a_tip + (2.0 * spin) * np.stack([-rd_tip[1], rd_tip[0]]) \
                - (spin * spin) * r_tip
        # int J_k . a: each point's integrand meets the accelerations that lie past it,
        # the later elements' and the payload's for an outer point, its own outer
        # point's for an inner one
        wa = a * w[:, :OUTER]
        per_element = wa.sum(axis=-1)
        past = np.cumsum(per_element[..., ::-1], axis=-1)[..., ::-1] - per_element \
            + (mu * a_tip)[..., None]
        tail = np.empty((2, stages, elements, per))
        tail[..., :OUTER] = past[..., None]
        tail[..., OUTER:] = np.repeat(wa, INNER, axis=-1)
        normal = (c * tail[1] - s * tail[0]) * w
        section = None
        if rot:
            section = rot * (hub_acc + ddphi[..., :OUTER])
            normal[..., :OUTER] += section * w[:, :OUTER]
        beam = normal.reshape(stages, -1) @ pts.reads
        tip_slope = lin.slope_index[-1]
        tip_spin = hub_acc[:, 0, 0] + acc[:, tip_slope]
        beam[:, tip_slope] += jp * tip_spin
        ww = w[:, :OUTER]
        hub = self.hub_inertia * hub_acc[:, 0, 0] \
            + np.sum((r[0] * a[1] - r[1] * a[0]) * ww, axis=(-1, -2)) \
            + mu * (r_tip[0] * a_tip[1] - r_tip[1] * a_tip[0]) + jp * tip_spin
        if rot:
            hub = hub + np.sum(section * ww, axis=(-1, -2))
        stage = _Stage(beam, hub, None, None, r_tip)
        if outputs:
            spin = rate[:, 0, 0]
            u = (rd if velocity else 0.0) + rate * np.stack([-r[1], r[0]])
            u_tip = (rd_tip if velocity else 0.0) + spin * np.stack([-r_tip[1], r_tip[0]])
            tip_rate = spin + p[:, tip_slope]
            turn = rate + dphi[..., :OUTER]
            stage.momentum = self.hub_inertia * spin \
                + np.sum((r[0] * u[1] - r[1] * u[0]) * ww, axis=(-1, -2)) \
                + mu * (r_tip[0] * u_tip[1] - r_tip[1] * u_tip[0]) \
                + rot * np.sum(turn * ww, axis=(-1, -2)) + jp * tip_rate
            stage.kinetic = 0.5 * (np.sum((u[0] ** 2 + u[1] ** 2) * ww, axis=(-1, -2))
                                   + mu * (u_tip[0] ** 2 + u_tip[1] ** 2)
                                   + rot * np.sum(turn ** 2 * ww, axis=(-1, -2))
                                   + jp * tip_rate ** 2)
        return stage

    def _forces(self, q, p) -> np.ndarray:
        """Give the elastic and damping forces K q + C q' (a row per stage)."""
        lin = self.linear
        force = (lin.stiffness.sparse() @ q.T).T
        if lin.damping is not None:
            force = force + (lin.damping.sparse() @ p.T).T
        return force

    # -- state ------------------------------------------------------------------------
    @property
    def unknowns(self) -> int:
        return self.linear.n_bending

    def initial_state(self, theta: float = 0.0) -> HermiteState:
        return self.linear.initial_state(theta)

    def resumed_state(self, theta: float, rate: float, torque: float,
                      motion: BeamMotion | None = None) -> HermiteState:
        """Give a state at hub angle theta turning at rate; `motion` sets the unknowns (v, v')."""
        return self.linear.resumed_state(theta, rate, torque, motion)

    def flat_state(self, state) -> np.ndarray:
        return self.linear.flat_state(state)

    def set_flat_state(self, state, y: np.ndarray) -> None:
        self.linear.set_flat_state(state, y)

    def tip_row(self) -> np.ndarray:
        """Give the row of the tip's nodal unknown v_N (the deflection to first order)."""
        return self.linear.tip_row()

    # -- stepping ---------------------------------------------------------------------
    def _solve_mass(self, q, rhs, weight: float = 1.0, scale: float = 0.0,
                    guess=None) -> np.ndarray:
        """
        Solve M(q) y = rhs by fixed-point passes on the undeformed mass M0.

        To NEWTON_TOLERANCE of max(weight |y|, scale): what weight y adds to
        a state of size `scale` needs no more digits than the state has.
        """
        lin = self.linear
        y = lin._mass_lu.solve(rhs) if guess is None else guess
        zero = np.zeros_like(q)
        last = math.inf
        for count in range(MASS_PASSES):
            residual = rhs - self._inertial(q, zero, y, 0.0, 0.0, velocity=False).beam[0]
            change = lin._mass_lu.solve(residual)
            y = y + change
            size = max(abs(weight) * float(np.max(np.abs(y))), scale)
            change = abs(weight) * float(np.max(np.abs(change)))
            if change <= NEWTON_TOLERANCE * size or (count > 1 and change >= 0.5 * last):
                break
            last = change
        return y

    def _jump(self, state: HermiteState, rate: float, momentum: float) -> float:
        """
        Jump the hub rate, keeping the beam's momentum M(q) q' + thetadot beta(q).

        Gives the hub momentum after it from `momentum`, the one before: it
        grows by the change times J(q) - beta.M(q)^-1 beta.
        """
        change = rate - state.rate
        if change:
            zero = np.zeros_like(state.v)
            unit = self._inertial(state.v, zero, zero, 0.0, 1.0, velocity=False)
            beta = unit.beam[0]
            scale = float(np.max(np.abs(state.v_rate), initial=0.0))
            # M(q)^-1 beta changes slowly with q: the last one starts the passes
            guess = state.stages.get(_WARM_JUMP) if state.stages is not None else None
            if guess is not None and guess.shape != beta.shape:
                guess = None
            y = self._solve_mass(state.v, beta, change, scale, guess)
            if state.stages is not None:
                state.stages[_WARM_JUMP] = y
            state.v_rate = state.v_rate - change * y
            state.rate = rate
            momentum += change * (float(unit.hub[0]) - float(beta @ y))
        return momentum

    def _collocate(self, stages, q0, p0, rate0, h, torque=None, motion=None):
        """
        Give (q1, p1, rate1, turn, work) after one Gauss collocation step of length h.

        torque None: the rate is held, or with `motion` (a SmoothPiece) the
        hub's rate and acceleration are the prescribed ones at the stage
        times; else the hub turns freely under `torque` and its angular
        acceleration is one more unknown per stage.  `work` is the hub's work
        over the step (the stage torques by the weights); the turn of a
        prescribed motion is the piece's own.
        Simplified Newton on the stage accelerations with the linear model's
        stage factors (bordered by the hub row for the torque drive).
        """
        lin = self.linear
        n = len(q0)
        free = torque is not None
        if motion is None and not free and rate0 == 0.0 and not q0.any() and not p0.any():
            return q0, p0, 0.0, 0.0, 0.0    # at rest and straight: the equilibrium, exactly
        lu = lin._stage(stages, h, rate0)
        # the last step's stage accelerations start the passes (a state's cache)
        warm = None if stages is None else stages.get(_WARM)
        acc = warm[0].copy() if warm is not None and warm[0].shape == (2, n) else np.zeros((2, n))
        hub_acc = warm[1].copy() if warm is not None and free else np.zeros(2)
        if motion is not None:
            prescribed = np.array([motion.motion[1][0], motion.motion[2][0]])
            hub_acc = np.array([motion.motion[1][1], motion.motion[2][1]])
        if free:
            border = lin._hub_column(np.zeros(n))
            border_solved = lu.solve(border.astype(complex))
            pivot = lin.rigid_inertia - complex(border @ border_solved)
        converged, last = False, math.inf
        scale = max(float(np.max(np.abs(q0), initial=0.0)),
                    h * float(np.max(np.abs(p0), initial=0.0)), 1e-300)
        for count in range(MAX_PASSES):
            qs = q0[None] + h * NODES[:, None] * p0[None] + h * h * (TABLEAU2 @ acc)
            ps = p0[None] + h * (TABLEAU @ acc)
            if motion is not None:
                rates = prescribed
            else:
                rates = rate0 + h * (TABLEAU @ hub_acc) if free else np.full(2, rate0)
            stage = self._inertial(qs, ps, acc, rates, hub_acc)
            residual = stage.beam + self._forces(qs, ps)
            hub_residual = stage.hub - torque if free else None
            rhs = _T_ROW @ residual.astype(complex)
            if free:
                hub_rhs = complex(_T_ROW @ hub_residual)
                solved = lu.solve(rhs)
                x_hub = (hub_rhs - border @ solved) / pivot
                x = solved - border_solved * x_hub
                d_hub = -2.0 * (_T_COLUMN * x_hub).real
            else:
                x = lu.solve(rhs)
            d_acc = -2.0 * np.outer(_T_COLUMN, x).real
            acc = acc + d_acc
            change = np.max(np.abs(d_acc))
            if free:
                hub_acc = hub_acc + d_hub
                change = max(change, float(np.max(np.abs(d_hub))))
            # the change it makes to the step's end, against the state's own size:
            # converged, or stalled at the rounding of the residual
            change *= h * h
            if not np.isfinite(change):
                break
            size = max(scale, h * h * float(np.max(np.abs(acc))))
            if change <= NEWTON_TOLERANCE * size \
                    or (count > 2 and change >= 0.5 * last and change <= STALL * size):
                converged = True
                break
            last = change
        if not converged:
            nan = np.full(n, np.nan)
            return nan, nan, math.nan, math.nan, math.nan
        if stages is not None:
            stages[_WARM] = (acc, hub_acc)
        q1 = q0 + h * p0 + h * h * (POSITION_WEIGHTS @ acc)
        p1 = p0 + h * (WEIGHTS @ acc)
        work = h * float(WEIGHTS @ (rates * stage.hub))
        if motion is not None:
            return q1, p1, motion.end_rate, motion.angle, work
        if free:
            rate1 = rate0 + h * float(WEIGHTS @ hub_acc)
            turn = h * rate0 + h * h * float(POSITION_WEIGHTS @ hub_acc)
            return q1, p1, rate1, turn, work
        return q1, p1, rate0, h * rate0, work

    def momentum(self, q, p, rate) -> float:
        """Hub angular momentum of the whole arm."""
        if rate == 0.0 and not q.any() and not p.any():
            return 0.0
        return float(self._inertial(q, p, np.zeros_like(q), rate, 0.0, outputs=True).momentum[0])

    def step_rates(self, state: HermiteState, pieces) -> float:
        """
        Advance one step made of pieces held in turn; give the mean torque.

        A piece is (duration, rate), the rate held, or a gauss_legendre.SmoothPiece,
        the hub's motion prescribed at the stage times (model/hermite.py's contract).
        """
        start = self._start_momentum(state)
        theta, x = state.theta, state.v
        before, work, total = start, 0.0, 0.0
        for piece in pieces:
            smooth = isinstance(piece, SmoothPiece)
            duration, rate = (piece.duration, piece.start_rate) if smooth else piece
            old_rate = state.rate
            after = self._jump(state, rate, before)
            state.v, state.v_rate, end_rate, turn, stage_work = self._collocate(
                state.stages, state.v, state.v_rate, rate, duration,
                motion=piece if smooth else None)
            state.theta += turn
            state.rate = end_rate
            end = self.momentum(state.v, state.v_rate, end_rate)
            driven = stage_work if smooth else rate * (end - after)
            work += 0.5 * (old_rate + rate) * (after - before) + driven
            total += duration
            before = end
        state.theta_prev, state.v_prev = theta, x
        state.step += 1
        state.torque = (before - start) / total
        state.work = work
        state.momentum_at = (state.v, state.v_rate, state.rate, before)
        return state.torque

    def _start_momentum(self, state: HermiteState) -> float:
        """Give the state's hub momentum, the last step's end value while it still holds."""
        known = state.momentum_at
        if known is not None and known[0] is state.v and known[1] is state.v_rate \
                and known[2] == state.rate:
            return known[3]
        return self.momentum(state.v, state.v_rate, state.rate)

    def step_angle(self, state: HermiteState, theta_next: float) -> float:
        """Advance with the hub angle prescribed at the next level (rate held over the step)."""
        h = self.time_step
        return self.step_rates(state, ((h, (theta_next - state.theta) / h),))

    def torque_rate(self, state: HermiteState, theta_next: float) -> float:
        """Give the hub rate of step_angle's torque: the rate held over the step."""
        return (theta_next - state.theta) / self.time_step

    def step_torque(self, state: HermiteState, torque: float) -> float:
        """Advance with the hub torque held over the step; the hub turns freely."""
        torque = float(torque)
        q1, p1, rate1, turn, _ = self._collocate(state.stages, state.v, state.v_rate,
                                                 state.rate, self.time_step, torque)
        state.theta_prev, state.v_prev = state.theta, state.v
        state.v, state.v_rate = q1, p1
        state.theta += turn
        state.rate = rate1
        state.step += 1
        state.torque = torque
        state.work = torque * turn
        return torque

    def step_torque_with(self, state, torque: float, hub) -> float:
        raise ValueError('hub friction with the large-deflection effect is not modelled')

    # -- outputs ----------------------------------------------------------------------
    def tip_position(self, state: HermiteState) -> np.ndarray:
        """Give the tip's position (x from the hub axis, y) in the turning frame."""
        zero = np.zeros_like(state.v)
        return self._inertial(state.v, zero, zero, 0.0, 0.0, velocity=False).tip[:, 0]

    def tip_deflection(self, state: HermiteState) -> float:
        """Give the tip's exact transverse position in the turning frame, int_0^1 sin phi."""
        return float(self.tip_position(state)[1])

    def tip_extension(self, state: HermiteState) -> float:
        """Give the tip's axial displacement: its foreshortening int_0^1 cos phi - 1."""
        return float(self.tip_position(state)[0] - self.linear.beam.hub_radius - 1.0)

    def root_moment(self, state: HermiteState) -> float:
        """Bending moment at the clamp, I* phi'(0), as the linear model has it."""
        return self.linear.root_moment(state)

    def rate(self, state: HermiteState) -> float:
        return state.rate

    def time(self, state: HermiteState) -> float:
        return state.step * self.time_step

    def energy(self, state: HermiteState) -> float:
        """Kinetic plus strain energy; changed only by the hub's work and by damping."""
        q, p, r = state.v, state.v_rate, state.rate
        kinetic = float(self._inertial(q, p, np.zeros_like(q), r, 0.0, outputs=True).kinetic[0])
        return kinetic + 0.5 * self.hub_inertia * r * r \
            + 0.5 * float(q @ self.linear.stiffness.matvec(q))

    def beam_motion(self, state: HermiteState) -> BeamMotion:
        """Give the nodal unknowns (v, v') and their rates along the beam, as the linear model."""
        return self.linear.beam_motion(state)

    def is_finite(self, state: HermiteState) -> bool:
        return self.linear.is_finite(state)

    # -- linearised about the undeformed beam: the linear model's -----------------------
    def natural_frequencies(self, count: int, spin: float = 0.0, hub: str = 'clamped'
                            ) -> np.ndarray:
        return self.linear.natural_frequencies(count, spin, hub)

    def modes(self, count: int, spin: float = 0.0, hub: str = 'clamped'):
        return self.linear.modes(count, spin, hub)

    def mode_amplitudes(self, state: HermiteState, count: int) -> np.ndarray:
        return self.linear.mode_amplitudes(state, count)

    def step_frequencies(self, count: int, spin: float = 0.0) -> np.ndarray:
        return self.linear.step_frequencies(count, spin)

    def step_frequency(self, mode: int, spin: float = 0.0) -> float:
        return self.linear.step_frequency(mode, spin)
