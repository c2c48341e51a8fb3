"""
M arms of one scene stepped at once, each with its own commands and state.

For Monte-Carlo studies and vector environments: every step advances all
arms by a few dense matrix products over the arms instead of M model calls.
It is the compiled Hermite model's own step (hermite.py: the 2-stage
Gauss scheme, a rate jump that keeps the beam's momentum, the bordered hub
row of the torque drive with its coefficients at the step's middle), from
that model's matrices; only the stage solve is written differently.

The stage matrix of a step at hub rate r is P + r^2 Q, with
P = M + a h C + (a h)^2 K and Q = (a h)^2 S (S the spin matrix).  Each
arm has its own r, so no factorization is shared; instead
P^-1 Q = V diag(lambda) V^-1 once, and

    (P + r^2 Q)^-1 = V diag(1 / (1 + r^2 lambda)) V^-1 P^-1,

so an arm's solve is two dense products and a division per mode.  This is
exact algebra: a batch equals M single runs (plant.Plant) to round-off
(test/test_model_batch.py).

Covered: the Hermite method with flexure, rotary inertia, centrifugal
stiffening, damping and a payload; velocity and torque drives.  Refused,
with the reason: extension (its Coriolis term is linear in r and breaks the
one decomposition), hub friction and an actuator (set-valued, per-arm
branches).  Sensors are the sim layer's; a batch reads the true state.
An arm whose tip passes plant.VALIDITY_LIMIT stops where it is (its
`fault` set) while the others go on, as the engine stops one arm.
"""
from __future__ import annotations

from flexbeam_sim.model.gauss_legendre import A as STAGE_ROOT
from flexbeam_sim.model.gauss_legendre import ALPHA
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.hermite import TORQUE_PASSES
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
import numpy as np


class BatchError(ValueError):
    """A scene, plant or command a batch cannot take; says which."""


class ArmBatch:
    """
    `arms` copies of `plant`'s arm (SI units, as plant.Plant), all at rest at angle 0.

    `step_velocity(rates)` / `step_torque(torques)` take one value per arm
    (a scalar is broadcast) and advance every arm not in fault one step.
    """

    def __init__(self, plant: Plant, arms: int):
        if not isinstance(arms, (int, np.integer)) or isinstance(arms, bool) or arms < 1:
            raise BatchError(f'arms must be an integer >= 1, got {arms!r}')
        model = plant.model
        if not isinstance(model, HermiteModel):
            raise BatchError(f'a batch steps the hermite beam model only, not '
                             f'{type(model).__name__} (method {plant.method!r})')
        if model.cross is not None:
            raise BatchError('a batch cannot step a scene with extension '
                             '(its Coriolis term is linear in the rate)')
        if plant.motor is not None:
            raise BatchError('a batch cannot step a scene with hub friction or an actuator')
        self.plant, self.model, self.arms = plant, model, int(arms)
        self._compile()
        self.reset()

    # -- the matrices, once -----------------------------------------------------------
    def _compile(self) -> None:
        m = self.model
        h = m.time_step
        ah = STAGE_ROOT * h
        mass, stiff, spin = m.mass.to_dense(), m.stiffness.to_dense(), m.spin.to_dense()
        damp = m.damping.to_dense() if m.damping is not None else np.zeros_like(mass)
        n = len(mass)
        p = mass + ah * damp + (ah * ah) * stiff
        p_inv = np.linalg.solve(p, np.eye(n))
        lam, vec = np.linalg.eig(p_inv @ ((ah * ah) * spin))
        t = np.linalg.solve(vec, p_inv)                   # V^-1 P^-1
        # stage right-hand side = R0 y + r^2 R2 y, y = (x, x')
        r0 = np.hstack([-h * stiff, -h * damp - (STAGE_ROOT * h * h) * stiff])
        r2 = np.hstack([-h * spin, -(STAGE_ROOT * h * h) * spin])
        e0, e2 = t @ r0, t @ r2
        self._lam = lam[:, None]
        # one real product gives (Re, Im) of both modal right-hand sides
        self._rhs = np.ascontiguousarray(np.vstack([e0.real, e0.imag, e2.real, e2.imag]))
        # (dx - h x', dx') = Re(2 alpha a h V z), Re(2 alpha V z) from z's (Re, Im)
        ux, uw = 2.0 * ALPHA * ah * vec, 2.0 * ALPHA * vec
        self._update = np.ascontiguousarray(np.block([[ux.real, -ux.imag],
                                                      [uw.real, -uw.imag]]))
        self._vec = vec
        self._col = (t @ m.coupling)[:, None]              # V^-1 P^-1 b
        self._spin = spin
        self._jump = np.linalg.solve(mass, m.coupling)[:, None]    # M^-1 b
        self._b = m.coupling
        self._j0 = m.rigid_inertia
        self._tip = int(m.deflection_index[-1])
        self._n = n
        self._ah = ah

    # -- state ------------------------------------------------------------------------
    def reset(self, arms=None) -> None:
        """
        Put every arm (or those `arms` selects: a mask or indices) back at rest at 0, no fault.

        The batch's clock (`steps`) goes back to 0 only when every arm is reset.
        """
        n = self._n
        if arms is None:
            self.y = np.zeros((2 * n, self.arms))      # (x, x') per arm, a column each
            self.theta = np.zeros(self.arms)
            self.theta_prev = np.zeros(self.arms)
            self.rate_nd = np.zeros(self.arms)         # model units
            self.torque_nd = np.zeros(self.arms)
            self.steps = 0
            self.fault = np.zeros(self.arms, dtype=bool)
            return
        for values in (self.theta, self.theta_prev, self.rate_nd, self.torque_nd):
            values[arms] = 0.0
        self.y[:, arms] = 0.0
        self.fault[arms] = False

    def _values(self, value, name: str) -> np.ndarray:
        values = np.broadcast_to(np.asarray(value, dtype=float), (self.arms,))
        if not np.all(np.isfinite(values)):
            raise BatchError(f'{name} must be finite for every arm')
        return values

    # -- stepping ---------------------------------------------------------------------
    def _modal_rhs(self, y, rate2):
        """Give z = V^-1 P^-1 (stage right-hand side) at the rates^2 `rate2`, complex (n, arms)."""
        n = self._n
        parts = self._rhs @ y
        real = parts[:n] + rate2 * parts[2 * n:3 * n]
        imag = parts[n:2 * n] + rate2 * parts[3 * n:]
        return real + 1j * imag

    def _apply(self, z):
        """(dx - h x', dx') from modal z (already divided by 1 + r^2 lambda)."""
        return self._update @ np.concatenate([z.real, z.imag])

    def _momentum(self, x, w, rate):
        spin_x = self._spin @ x
        return (self._j0 - np.einsum('ij,ij->j', x, spin_x)) * rate + self._b @ w

    def step_velocity(self, rates) -> None:
        """Hold each arm's hub rate (rad/s) over the next step, as Plant.step_velocity."""
        rates = self._values(rates, 'rates')
        dt = self.plant.time_step
        theta_next = self.theta + rates * dt
        h, n = self.model.time_step, self._n
        live = ~self.fault
        rate = np.where(live, (theta_next - self.theta) / h, self.rate_nd)
        x, w = self.y[:n], self.y[n:]
        start = self._momentum(x, w, self.rate_nd)
        change = rate - self.rate_nd
        w = w - self._jump * change          # the jump keeps the beam's momentum
        y = np.vstack([x, w])
        r2 = rate * rate
        z = self._modal_rhs(y, r2) / (1.0 + r2 * self._lam)
        d = self._apply(z)
        x_new, w_new = x + h * w + d[:n], w + d[n:]
        end = self._momentum(x_new, w_new, rate)
        self._commit(live, np.vstack([x_new, w_new]), self.theta + rate * h, rate,
                     (end - start) / h)

    def step_torque(self, torques) -> None:
        """Apply each arm's hub torque (N m) over the next step, as Plant.step_torque."""
        torque = self._values(torques, 'torques') / self.plant.beam.torque_scale
        h, n, ah = self.model.time_step, self._n, self._ah
        live = ~self.fault
        x, w, r = self.y[:n], self.y[n:], self.rate_nd
        parts = self._rhs @ self.y
        spin_x = self._spin @ x
        x_c, r_c, spin_c = x, r, spin_x
        for _ in range(TORQUE_PASSES):
            r2 = r_c * r_c
            scale = 1.0 / (1.0 + r2 * self._lam)
            z = (parts[:n] + r2 * parts[2 * n:3 * n]) \
                + 1j * (parts[n:2 * n] + r2 * parts[3 * n:])
            y_rhs = self._vec @ (z * scale)
            y_col = self._vec @ (self._col * scale)
            gyro = -spin_c
            hub_force = torque - 2.0 * r_c * np.einsum('ij,ij->j', gyro, w)
            pivot = self._j0 - np.einsum('ij,ij->j', x_c, spin_c)
            row = self._b[:, None] + (2.0 * ah * r_c) * gyro
            omega_hub = (h * hub_force - np.einsum('ij,ij->j', row, y_rhs)) \
                / (pivot - np.einsum('ij,ij->j', row, y_col))
            omega = y_rhs - y_col * omega_hub
            dx = h * w + (2.0 * ALPHA * ah * omega).real
            dw = (2.0 * ALPHA * omega).real
            dtheta = h * r + (2.0 * ALPHA * ah * omega_hub).real
            drate = (2.0 * ALPHA * omega_hub).real
            x_c, r_c = x + 0.5 * dx, r + 0.5 * drate
            spin_c = self._spin @ x_c
        self._commit(live, np.vstack([x + dx, w + dw]), self.theta + dtheta, r + drate, torque)

    def _commit(self, live, y, theta, rate, torque) -> None:
        if live.all():
            self.theta_prev, self.y = self.theta, y
            self.theta, self.rate_nd, self.torque_nd = theta, rate, torque
        else:
            self.theta_prev = np.where(live, self.theta, self.theta_prev)
            self.y = np.where(live, y, self.y)
            self.theta = np.where(live, theta, self.theta)
            self.rate_nd = np.where(live, rate, self.rate_nd)
            self.torque_nd = np.where(live, torque, self.torque_nd)
        self.steps += 1
        tip = self.y[self._tip]
        bad = ~(np.abs(tip) <= VALIDITY_LIMIT) | ~np.isfinite(self.theta)
        self.fault |= bad

    # -- outputs (SI, one value per arm) --------------------------------------------------
    @property
    def time(self) -> float:
        """Give the batch's simulation time, s (a faulted arm's state stays at its fault)."""
        return self.steps * self.plant.time_step

    @property
    def hub_angle(self) -> np.ndarray:
        return self.theta.copy()

    @property
    def hub_rate(self) -> np.ndarray:
        return (self.theta - self.theta_prev) / self.plant.time_step

    @property
    def hub_torque(self) -> np.ndarray:
        return self.torque_nd * self.plant.beam.torque_scale

    @property
    def tip_deflection(self) -> np.ndarray:
        return self.y[self._tip] * self.plant.beam.length
