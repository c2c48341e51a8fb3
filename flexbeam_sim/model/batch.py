"""
Arms stepped at once, each with its own commands and state.

For Monte-Carlo studies and vector environments: every step advances all
arms by a few dense matrix products over the arms instead of one model
call per arm.  It is the compiled Hermite model's own step (hermite.py:
the 2-stage Gauss scheme, a rate jump that keeps the beam's momentum, the
bordered hub row of the torque drive with its coefficients at the step's
middle), from that model's matrices; only the stage solve is written
differently.

The arms come in groups: every arm of a group is a copy of one plant, and
each group may be a different plant (another beam, payload or hub) with
the same unknowns and the same time step.  `ArmBatch(plant, arms)` is one
group; `ArmBatch.grouped(plants, arms)` one group per plant.  A group's
matrices are shared by its arms, so a big group is a dense product per
step; many small groups are a stack of small products (np.matmul).

The stage matrix of a step at hub rate r is Z(r) = P + r^2 Q, with
P = M + a h C + (a h)^2 K and Q = (a h)^2 S (S the spin matrix).  Each
arm has its own r, so no factorization is shared; instead
P^-1 Q = V diag(lambda) V^-1 once per group, and

    Z(r)^-1 = V diag(1 / (1 + r^2 lambda)) V^-1 P^-1.

The stage right-hand side is f = -(K + r^2 S) u - h C x' with
u = h x + a h^2 x'.  Since (K + r^2 S) u = (Z(r) u - (M + a h C) u) / (a h)^2,

    Z(r)^-1 f = Z(r)^-1 g - u / (a h)^2,   g = (M x / (a h) + C x + M x') / a,

and g does not depend on r: one product B (x, x') with B = V^-1 P^-1 [..]
gives every arm's modal right-hand side, a division per mode applies its
own rate, and one more product V gives the step (the u term cancels h x'
in the update of x exactly and leaves 12 x / h in that of x'; a velocity
step's rate jump, x' -= M^-1 b dr, is one more column of each product
times a row of the state that holds each arm's dr).  This is
exact algebra: a batch equals single runs (plant.Plant) to round-off
(test/test_model_batch.py), though the x / h terms cancel in the update
of x', which costs digits against a right-hand side taken with K
(docs/batch.md).

Covered: the Hermite method with flexure, rotary inertia, centrifugal
stiffening, damping and a payload; velocity and torque drives.  Refused,
with the reason: extension (its Coriolis term is linear in r and breaks the
one decomposition), hub friction and an actuator (set-valued, per-arm
branches), and held steps other than the double-precision Gauss step
(hermite-exact, extended precision).  Sensors are the sim layer's; a
batch reads the true state.
An arm whose tip passes plant.VALIDITY_LIMIT stops where it is (its
`fault` set) while the others go on, as the engine stops one arm.

With `threads` > 1 the arms are split into contiguous parts, one a
thread, and every part takes the whole step over its own columns (its own
work arrays); only the per-arm bookkeeping before and after is the
caller's.  numpy leaves the interpreter lock in the products and in the
passes over arrays, so the parts run on as many cores.

A velocity step's hub torque (the change of the hub momentum, a product
over every arm) is worked out when it is read, from the state the step
began at (kept until the next step writes over it) and the state now.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import weakref

from flexbeam_sim.model import blas_threads
from flexbeam_sim.model.gauss_legendre import A as STAGE_ROOT
from flexbeam_sim.model.gauss_legendre import ALPHA
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.hermite import TORQUE_PASSES
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
import numpy as np

# Re(2 alpha / a^2): the x' update's share of -u / (a h)^2, times h
_U_SHARE = -(2.0 * ALPHA / (STAGE_ROOT * STAGE_ROOT)).real


class BatchError(ValueError):
    """A scene, plant or command a batch cannot take; says which."""


def _check_plant(plant: Plant) -> HermiteModel:
    model = plant.model
    if not isinstance(model, HermiteModel):
        raise BatchError(f'a batch steps the hermite beam model only, not '
                         f'{type(model).__name__} (method {plant.method!r})')
    if model.cross is not None:
        raise BatchError('a batch cannot step a scene with extension '
                         '(its Coriolis term is linear in the rate)')
    if plant.motor is not None:
        raise BatchError('a batch cannot step a scene with hub friction or an actuator')
    if model.held_scheme != 'gauss' or model.extended_precision:
        raise BatchError('a batch steps the double-precision Gauss scheme only '
                         f'(held_scheme {model.held_scheme!r}, extended precision '
                         f'{model.extended_precision})')
    return model


def _compile(plant: Plant) -> dict:
    """Give one plant's matrices for the batch step (the state of an arm is a column)."""
    m = plant.model
    h = m.time_step
    ah = STAGE_ROOT * h
    mass, stiff, spin = m.mass.to_dense(), m.stiffness.to_dense(), m.spin.to_dense()
    damp = m.damping.to_dense() if m.damping is not None else np.zeros_like(mass)
    n = len(mass)
    p = mass + ah * damp + (ah * ah) * stiff
    p_inv = np.linalg.solve(p, np.eye(n))
    lam, vec = np.linalg.eig(p_inv @ ((ah * ah) * spin))
    t = np.linalg.solve(vec, p_inv)                        # V^-1 P^-1
    b = t @ np.hstack([(mass / ah + damp) / STAGE_ROOT, mass / STAGE_ROOT])
    ux, uw = 2.0 * ALPHA * ah * vec, 2.0 * ALPHA * vec
    col = t @ m.coupling                                   # V^-1 P^-1 b
    return {
        'rhs': np.vstack([b.real, b.imag]),                # (Re, Im) of B (x, x')
        # (dx, dx' - 12 x / h) = Re(2 alpha (a h, 1) V e) from e's (Re, Im)
        'update': np.block([[ux.real, -ux.imag], [uw.real, -uw.imag]]),
        # (1 + r^2 Re lambda, -r^2 Im lambda) = this @ (r^2, 1): the scale's
        # denominators in one product, not three passes over the arms
        'scale_terms': np.block([[lam.real[:, None], np.ones((n, 1))],
                                 [-lam.imag[:, None], np.zeros((n, 1))]]),
        # the hub's stage column V^-1 P^-1 b: (Re, Im) of col . v for v's (Re, Im)
        # stacked, and (Re, Im) of col w for a complex number w's (Re, Im)
        'col_rows': np.block([[col.real, -col.imag], [col.imag, col.real]]),
        'col_cols': np.block([[col.real[:, None], -col.imag[:, None]],
                              [col.imag[:, None], col.real[:, None]]]),
        'spin': spin,
        # S x, Re and Im of V^T S x in one product
        'spin_vec': np.vstack([spin, (vec.T @ spin).real, (vec.T @ spin).imag]),
        'jump': np.linalg.solve(mass, m.coupling)[:, None],          # M^-1 b
        'b': m.coupling[None, :],
        'bv_re': (m.coupling @ vec).real[:, None], 'bv_im': (m.coupling @ vec).imag[:, None],
        'u_share': np.array([[_U_SHARE / h]]),
        'j0': np.array([m.rigid_inertia]),
        'h': np.array([h]),
        'torque_scale': np.array([plant.beam.torque_scale]),
        'length': np.array([plant.beam.length]),
    }


class _Part:
    """One thread's share of the arms: groups `g`, arms `a` of each, its own work arrays."""

    __slots__ = ('g', 'a', 'work')

    def __init__(self, g: slice, a: slice):
        self.g, self.a, self.work = g, a, None


def _shares(count: int, parts: int) -> list:
    """Give `parts` contiguous ranges of 0..count-1, as equal as integers allow."""
    return [slice(i * count // parts, (i + 1) * count // parts) for i in range(parts)]


def _parts(groups: int, per_group: int, threads: int) -> list:
    """Split the arms into one part per thread: by groups where there are enough, else by arms."""
    every = slice(None)
    if threads == 1:
        return [_Part(every, every)]
    if groups >= threads:
        return [_Part(g, every) for g in _shares(groups, threads)]
    return [_Part(every, a) for a in _shares(per_group, min(threads, per_group))]


class ArmBatch:
    """
    `arms` copies of `plant`'s arm (SI units, as plant.Plant), all at rest at angle 0.

    `step_velocity(rates)` / `step_torque(torques)` take one value per arm
    (a scalar is broadcast) and advance every arm not in fault one step.
    Per-arm outputs are flat arrays, group after group.

    `threads` (default 1: the caller's thread only) splits the arms into
    that many contiguous parts, each stepped in its own thread (numpy
    leaves the interpreter lock in its products and passes over arrays),
    with OpenBLAS's own threads held at one meanwhile (blas_threads.py).
    Every arm's arithmetic is the same whatever the split, so the results
    do not depend on `threads` beyond round-off.  Use at most one thread a
    free core: a batch already run in a process pool wants 1.
    """

    def __init__(self, plant: Plant, arms: int, threads: int = 1):
        self._build([plant], arms, threads)

    @classmethod
    def grouped(cls, plants, arms: int = 1, threads: int = 1) -> 'ArmBatch':
        """
        Give a batch of one group of `arms` arms per plant (the plants may differ).

        The plants must have the same grid and time step.  Arm j of group
        g is arm g * arms + j of the flat outputs and commands.
        """
        batch = cls.__new__(cls)
        batch._build(list(plants), arms, threads)
        return batch

    def _build(self, plants, arms, threads) -> None:
        for name, value in (('arms', arms), ('threads', threads)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise BatchError(f'{name} must be an integer >= 1, got {value!r}')
        if not plants:
            raise BatchError('a batch needs at least one plant')
        models = [_check_plant(p) for p in plants]
        first = plants[0]
        for plant, model in zip(plants, models):
            if model.n_bending != models[0].n_bending:
                raise BatchError(f'every plant of a batch must have the same unknowns: '
                                 f'{model.n_bending} against {models[0].n_bending}')
            if plant.time_step != first.time_step:
                raise BatchError(f'every plant of a batch must have the same time step: '
                                 f'{plant.time_step} s against {first.time_step} s')
        self.plant, self.model = first, models[0]
        self.groups, self.per_group = len(plants), int(arms)
        self.arms = self.groups * self.per_group
        self.time_step = first.time_step
        compiled = {}
        for plant in plants:          # a plant given twice is compiled once
            if id(plant) not in compiled:
                compiled[id(plant)] = _compile(plant)
        # every entry is stacked over the groups, (groups, ...), or over one group
        # when all are the same plant: it broadcasts against (groups, ., arms)
        self._shared = len(compiled) == 1
        parts = list(compiled.values()) if self._shared else [compiled[id(p)] for p in plants]
        self._c = {key: np.ascontiguousarray(np.stack([c[key] for c in parts]))
                   for key in parts[0]}
        self._n = self.model.n_bending
        self._tip = int(self.model.deflection_index[-1])
        self.threads = int(threads)
        self._parts = _parts(self.groups, self.per_group, self.threads)
        self._pool = None
        if len(self._parts) > 1:
            self._pool = ThreadPoolExecutor(len(self._parts) - 1, 'ArmBatch')
            weakref.finalize(self, self._pool.shutdown, wait=False)
        n2 = 2 * self._n
        groups_c = self._c['rhs'].shape[0]
        self._c['rhs_jump'] = np.zeros((groups_c, n2, n2 + 1))
        self._c['update_jump'] = np.zeros((groups_c, n2, n2 + 1))
        self._jump_of = None            # the `jump` the two above were made from
        self._next = None
        self._scaled_rate = None        # the rates the parts' modal scale d is for
        self.reset()

    # -- state ------------------------------------------------------------------------
    def reset(self, arms=None) -> None:
        """
        Put every arm (or those `arms` selects: a mask or indices) back at rest at 0, no fault.

        The batch's clock (`steps`) goes back to 0 only when every arm is reset.
        """
        shape = (self.groups, self.per_group)
        if arms is None:
            # (x, x') columns, and a row for the rate jump of the step under way
            self._y_jump = np.zeros((self.groups, 2 * self._n + 1, self.per_group))
            self.y = self._y_jump[:, :2 * self._n]
            self.theta = np.zeros(shape)
            self.theta_prev = np.zeros(shape)
            self.rate_nd = np.zeros(shape)              # model units
            self.torque_nd = np.zeros(shape)
            self._momentum_now = np.zeros(shape)        # at (y, rate_nd); None: not yet taken
            self._torque_from = None                    # (y, rate_nd, momentum) a step began at
            self.steps = 0
            self._fault = np.zeros(shape, dtype=bool)
            return
        self._settle()
        select = np.zeros(self.arms, dtype=bool)
        select[arms] = True
        select = select.reshape(shape)
        for values in (self.theta, self.theta_prev, self.rate_nd, self.torque_nd,
                       self._momentum_now):
            values[select] = 0.0
        self.y[np.broadcast_to(select[:, None, :], self.y.shape)] = 0.0
        self._fault[select] = False

    def _values(self, value, name: str) -> np.ndarray:
        values = np.broadcast_to(np.asarray(value, dtype=float), (self.arms,))
        if not np.all(np.isfinite(values)):
            raise BatchError(f'{name} must be finite for every arm')
        return values.reshape(self.groups, self.per_group)

    # -- the parts ----------------------------------------------------------------------
    def _each(self, step, *args) -> None:
        """Run step(part, *args) for every part, the first here and the others in the pool."""
        if self._pool is None:
            step(self._parts[0], *args)
            return
        with blas_threads.one_thread():
            futures = [self._pool.submit(step, part, *args) for part in self._parts[1:]]
            try:
                step(self._parts[0], *args)
            finally:
                for future in futures:
                    future.result()

    def _matrices(self, part: _Part) -> dict:
        """Give the part's groups' matrices (read at every step: a test swaps one)."""
        if self._shared or part.g == slice(None):
            return self._c
        return {key: value[part.g] for key, value in self._c.items()}

    def _work(self, part: _Part) -> dict:
        """Give a part's work arrays, made once (new arrays each step cost more)."""
        n2 = 2 * self._n
        groups = len(range(self.groups)[part.g])
        arms = len(range(self.per_group)[part.a])
        if part.work is None or part.work['z'].shape != (groups, n2, arms):
            work = {name: np.empty((groups, n2, arms)) for name in ('z', 'e', 'd', 'rvd', 'zc')}
            work['hub'] = np.empty((groups, 2, arms))
            work['e_jump'] = np.empty((groups, n2 + 1, arms))
            work['terms'] = np.ones((groups, 2, arms))              # (r^2, 1)
            work.update({name: np.empty((groups, n2 // 2, arms)) for name in (
                'c', 'size', 'rv_re', 'rv_im', 'u_re', 'u_im',
                'x_c')})
            work['spun'] = np.empty((groups, 3 * n2 // 2, arms))
            part.work = work
        return part.work

    def _next_state(self) -> np.ndarray:
        """Give the array the step writes the new states into (the one before last)."""
        if self._next is None or self._next.shape != self._y_jump.shape:
            self._next = np.zeros_like(self._y_jump)
        return self._next[:, :2 * self._n]

    def _jump_products(self) -> None:
        """
        Make the products' columns for the rate jump, from `jump` (M^-1 b) when it changes.

        The jump w -= M^-1 b dr of the step's start is a column of each
        product times the row of jumps dr (B's: -B_w M^-1 b; the update's:
        -M^-1 b in its x' rows), so it costs no pass over the arms.
        """
        c, n = self._c, self._n
        if self._jump_of is not c['jump']:
            c['rhs_jump'][:, :, :2 * n] = c['rhs']
            c['rhs_jump'][:, :, 2 * n] = -np.matmul(c['rhs'][:, :, n:], c['jump'])[:, :, 0]
            c['update_jump'][:, :, :2 * n] = c['update']
            c['update_jump'][:, n:, 2 * n] = -c['jump'][:, :, 0]
            self._jump_of = c['jump']

    # -- stepping ---------------------------------------------------------------------
    def step_velocity(self, rates) -> None:
        """Hold each arm's hub rate (rad/s) over the next step, as Plant.step_velocity."""
        rates = self._values(rates, 'rates')
        h = self._c['h']
        theta_next = self.theta + rates * self.time_step
        live = ~self._fault
        rate = np.where(live, (theta_next - self.theta) / h, self.rate_nd)
        # d = 1 / (1 + r^2 lambda) per mode and arm; the same rates (a held
        # command) give the same d, so it is kept from the step before
        held = self._scaled_rate is not None and np.array_equal(self._scaled_rate, rate)
        y = self._next_state()
        if not live.all():
            self._settle()              # the stopped arms keep their torque and momentum
        start = self.y, self.rate_nd, self._momentum_now
        self._jump_products()
        np.subtract(rate, self.rate_nd, out=self._y_jump[:, 2 * self._n])
        self._each(self._velocity_part, rate, held, y)
        self._scaled_rate = rate.copy()
        if live.all():
            self._commit(live, y, self.theta + rate * h, rate, None, None)
            self._torque_from = start
        else:
            end = self._momentum_of(y, rate)
            self._commit(live, y, self.theta + rate * h, rate,
                         (end - self._momentum_now) / h, end)

    def _settle(self) -> None:
        """
        Work out the hub torques and momenta the steps left to be worked out when read.

        A velocity step's hub torque is the change of the hub momentum over
        the step; the momentum costs a product over every arm (S x), so
        it is taken only when a torque is read or an arm stops (from the
        state the step started from, still in the array the next step
        writes into, and the state now).
        """
        if self._torque_from is not None:
            y, rate, momentum = self._torque_from
            if momentum is None:
                momentum = self._momentum_of(y, rate)
            self._momentum_now = self._momentum_of(self.y, self.rate_nd)
            self.torque_nd = (self._momentum_now - momentum) / self._c['h']
            self._torque_from = None
        elif self._momentum_now is None:
            self._momentum_now = self._momentum_of(self.y, self.rate_nd)

    def _momentum_of(self, y, rate) -> np.ndarray:
        """Give the hub momentum of every arm at states y, hub rates `rate` (model units)."""
        n = self._n
        return _momentum(self._c, y[:, :n], y[:, n:], rate, np.empty(y[:, :n].shape))

    def _velocity_part(self, part, rate, held, y_next) -> None:
        c, work, n = self._matrices(part), self._work(part), self._n
        g, a = part.g, part.a
        y_jump, rate = self._y_jump[g, :, a], rate[g, a]
        z, e, d, tmp = work['z'], work['e_jump'], work['d'], work['c']
        x = y_jump[:, :n]
        # B (x, x' - M^-1 b dr): the jump keeps the beam's momentum
        _into(c['rhs_jump'], y_jump, z)
        if not held:
            _scale_into(c, rate, work)
        _complex_product(d[:, :n], d[:, n:], z[:, :n], z[:, n:], e[:, :n], e[:, n:2 * n], tmp)
        np.copyto(e[:, 2 * n], y_jump[:, 2 * n])
        out = y_next[g, :, a]
        _into(c['update_jump'], e, out)       # the update, and the jump in x'
        out += y_jump[:, :2 * n]
        np.multiply(c['u_share'], x, out=tmp)
        out[:, n:] += tmp

    def step_torque(self, torques) -> None:
        """Apply each arm's hub torque (N m) over the next step, as Plant.step_torque."""
        torque = self._values(torques, 'torques') / self._c['torque_scale']
        live = ~self._fault
        self._scaled_rate = None                  # the parts' d are overwritten
        y = self._next_state()
        if not live.all():
            self._settle()              # the stopped arms keep their torque and momentum
        dtheta, drate = np.empty(torque.shape), np.empty(torque.shape)
        self._each(self._torque_part, torque, y, dtheta, drate)
        rate = self.rate_nd + drate
        if live.all():
            self._torque_from = None              # every arm's torque is the command
            self._commit(live, y, self.theta + dtheta, rate, torque, None)
        else:
            self._commit(live, y, self.theta + dtheta, rate, torque, self._momentum_of(y, rate))

    def _torque_part(self, part, torque, y_next, dtheta_out, drate_out) -> None:
        c, work, n = self._matrices(part), self._work(part), self._n
        g, a = part.g, part.a
        state, torque = self.y[g, :, a], torque[g, a]
        h = c['h']
        ah = STAGE_ROOT * h                       # (groups or 1, 1)
        ah_re, ah_im = ah.real, ah.imag
        x, w, r = state[:, :n], state[:, n:], self.rate_nd[g, a]
        z, e, spun = work['z'], work['e'], work['spun']
        y = y_next[g, :, a]
        d, tmp = work['d'], work['c']
        d_re, d_im = d[:, :n], d[:, n:]
        rv_re, rv_im, rvd, zc = work['rv_re'], work['rv_im'], work['rvd'], work['zc']
        hub = work['hub']
        u_re, u_im, x_c = work['u_re'], work['u_im'], work['x_c']
        _into(c['rhs'], state, z)
        z_re, z_im = z[:, :n], z[:, n:]
        e_re, e_im = e[:, :n], e[:, n:]
        # the right-hand side's -u / (a h)^2 share, u = h x + a h^2 x'
        inv = -1.0 / (ah * ah)
        np.multiply(h[:, :, None], x, out=u_re)
        np.multiply((STAGE_ROOT.real * h * h)[:, :, None], w, out=tmp)
        u_re += tmp
        np.multiply((STAGE_ROOT.imag * h * h)[:, :, None], w, out=u_im)
        np.multiply(u_im, inv.imag[:, :, None], out=tmp)     # Im(u) Im(inv)
        np.multiply(u_im, inv.real[:, :, None], out=u_im)
        u_im += inv.imag[:, :, None] * u_re
        u_re *= inv.real[:, :, None]
        u_re -= tmp
        b_u_re = _times(c['b'], u_re)[:, 0]
        b_u_im = _times(c['b'], u_im)[:, 0]
        np.copyto(x_c, x)
        r_c = r
        for step in range(TORQUE_PASSES):
            _scale_into(c, r_c, work)
            _into(c['spin_vec'], x_c, spun)
            spin_c, sv_re, sv_im = spun[:, :n], spun[:, n:2 * n], spun[:, 2 * n:]
            # the hub row b - 2 a h r_c S x_c: its products with V and with u
            f = 2.0 * r_c
            fa_re, fa_im = (f * ah_re)[:, None, :], (f * ah_im)[:, None, :]
            np.multiply(fa_re, sv_re, out=rv_re)
            np.multiply(fa_im, sv_im, out=tmp)
            rv_re -= tmp
            np.subtract(c['bv_re'], rv_re, out=rv_re)
            np.multiply(fa_re, sv_im, out=rv_im)
            np.multiply(fa_im, sv_re, out=tmp)
            rv_im += tmp
            np.subtract(c['bv_im'], rv_im, out=rv_im)
            # with rv d the hub row's products need neither e = d z nor k = d col:
            # rv.e = (rv d).z and rv.k = (rv d).col, one product over the modes
            _complex_product(rv_re, rv_im, d_re, d_im, rvd[:, :n], rvd[:, n:], tmp)
            rvd_re, rvd_im = rvd[:, :n], rvd[:, n:]
            s_u_re, s_u_im = _dot(spin_c, u_re), _dot(spin_c, u_im)
            ru_re = b_u_re - f * (ah_re * s_u_re - ah_im * s_u_im)
            ru_im = b_u_im - f * (ah_re * s_u_im + ah_im * s_u_re)
            num_re = _dot(rvd_re, z_re) - _dot(rvd_im, z_im) + ru_re
            num_im = _dot(rvd_re, z_im) + _dot(rvd_im, z_re) + ru_im
            den = _times(c['col_rows'], rvd)
            den_re, den_im = den[:, 0], den[:, 1]
            hub_force = torque + f * _dot(spin_c, w)
            pivot = c['j0'] - _dot(x_c, spin_c)
            top_re, top_im = h * hub_force - num_re, -num_im
            bot_re, bot_im = pivot - den_re, -den_im
            size = bot_re * bot_re + bot_im * bot_im
            hub_re = ((top_re * bot_re + top_im * bot_im) / size)[:, None, :]
            hub_im = ((top_im * bot_re - top_re * bot_im) / size)[:, None, :]
            # omega = V d (z - col omega_hub) + the u share
            hub[:, 0], hub[:, 1] = hub_re[:, 0], hub_im[:, 0]
            _into(c['col_cols'], hub, zc)
            np.subtract(z, zc, out=zc)
            _complex_product(d_re, d_im, zc[:, :n], zc[:, n:], e_re, e_im, tmp)
            weight = 2.0 * ALPHA * ah
            dtheta = h * r + (weight.real * hub_re[:, 0] - weight.imag * hub_im[:, 0])
            drate = (2.0 * ALPHA).real * hub_re[:, 0] - (2.0 * ALPHA).imag * hub_im[:, 0]
            if step + 1 < TORQUE_PASSES:
                # a pass before the last gives only the step's middle: x and the rate
                _into(c['update'][:, :n], e, y[:, :n])
                y[:, :n] += x
                np.add(x, y[:, :n], out=x_c)
                x_c *= 0.5
                r_c = r + 0.5 * drate
        _into(c['update'], e, y)
        y += state
        np.multiply(c['u_share'], x, out=tmp)
        y[:, n:] += tmp
        dtheta_out[g, a], drate_out[g, a] = dtheta, drate

    def _commit(self, live, y, theta, rate, torque, momentum) -> None:
        if not live.all():
            np.copyto(y, self.y, where=~live[:, None, :])
        # the state before is the array the next step writes into
        self._y_jump, self._next = self._next, self._y_jump
        self.y = self._y_jump[:, :2 * self._n]
        if live.all():
            self.theta_prev = self.theta
            self.theta, self.rate_nd, self.torque_nd = theta, rate, torque
            self._momentum_now = momentum
        else:
            self.theta_prev = np.where(live, self.theta, self.theta_prev)
            self.theta = np.where(live, theta, self.theta)
            self.rate_nd = np.where(live, rate, self.rate_nd)
            self.torque_nd = np.where(live, torque, self.torque_nd)
            self._momentum_now = np.where(live, momentum, self._momentum_now)
        self.steps += 1
        tip = self.y[:, self._tip]
        bad = ~(np.abs(tip) <= VALIDITY_LIMIT) | ~np.isfinite(self.theta)
        self._fault |= bad

    # -- outputs (SI, one value per arm) --------------------------------------------------
    def _flat(self, values) -> np.ndarray:
        return np.broadcast_to(values, (self.groups, self.per_group)).reshape(-1).copy()

    @property
    def fault(self) -> np.ndarray:
        """Give whether each arm has passed the validity limit (and stopped there)."""
        return self._flat(self._fault)

    @property
    def time(self) -> float:
        """Give the batch's simulation time, s (a faulted arm's state stays at its fault)."""
        return self.steps * self.time_step

    @property
    def hub_angle(self) -> np.ndarray:
        return self._flat(self.theta)

    @property
    def hub_rate(self) -> np.ndarray:
        return self._flat((self.theta - self.theta_prev) / self.time_step)

    @property
    def hub_torque(self) -> np.ndarray:
        self._settle()
        return self._flat(self.torque_nd * self._c['torque_scale'])

    @property
    def tip_deflection(self) -> np.ndarray:
        return self._flat(self.y[:, self._tip] * self._c['length'])

    @property
    def beam_state(self) -> np.ndarray:
        """Give each arm's model state (x, x') in model units, a row per arm."""
        return np.moveaxis(self.y, 1, 2).reshape(self.arms, -1).copy()


def _complex_product(a_re, a_im, b_re, b_im, out_re, out_im, tmp) -> None:
    """Write (Re, Im) of the elementwise product a b into out_re, out_im (tmp: scratch)."""
    np.multiply(a_re, b_re, out=out_re)
    np.multiply(a_im, b_im, out=tmp)
    out_re -= tmp
    np.multiply(a_re, b_im, out=out_im)
    np.multiply(a_im, b_re, out=tmp)
    out_im += tmp


def _dot(a, b):
    """Give the column-wise dot product of (groups, n, arms) arrays."""
    return np.einsum('gia,gia->ga', a, b)


def _times(matrix, columns):
    """Give matrix @ columns per group: (groups or 1, i, j) x (groups, j, arms)."""
    if matrix.shape[0] == 1 and columns.shape[0] == 1:
        return (matrix[0] @ columns[0])[None]
    return np.matmul(matrix, columns)


def _into(matrix, columns, out) -> None:
    """Write matrix @ columns per group into out."""
    if matrix.shape[0] == 1 and columns.shape[0] == 1:
        np.matmul(matrix[0], columns[0], out=out[0])
    else:
        np.matmul(matrix, columns, out=out)


def _momentum(c, x, w, rate, work):
    """Give the hub momentum (J0 - x.S x) rate + b.x' of every arm (`work`: scratch)."""
    _into(c['spin'], x, work)
    return (c['j0'] - _dot(x, work)) * rate + _times(c['b'], w)[:, 0]


def _scale_into(c, rate, work) -> None:
    """Write (Re, Im) of 1 / (1 + r^2 lambda) per group, mode and arm into work['d']."""
    d, terms, tmp, size = work['d'], work['terms'], work['c'], work['size']
    n = d.shape[1] // 2
    np.multiply(rate, rate, out=terms[:, 0])
    _into(c['scale_terms'], terms, d)           # Im(1 / z) = -Im(z) / |z|^2
    d_re, d_im = d[:, :n], d[:, n:]
    np.multiply(d_re, d_re, out=tmp)
    np.multiply(d_im, d_im, out=size)
    size += tmp
    np.reciprocal(size, out=size)
    d_re *= size
    d_im *= size
