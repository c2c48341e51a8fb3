"""
Several model steps at once where the step is linear and time-invariant.

While the hub turns at a constant rate (a held velocity, or a trajectory
segment between two knots) every coefficient of a finite-difference step
is fixed: the spin terms see the same rate squared, the hub's acceleration
is zero and the step matrix keeps its factors.  The step is then an affine
map of the beam's flat state y (both time levels of the unknowns),

    y <- A y + sum_j s_j g_j,

and k steps are one product with the precomputed A^k and the summed
inputs.  `Transition` builds that map from any function that takes one
step of a flat state (by probing it with unit vectors), so the result is
the model's own discrete solution, up to round-off; it knows nothing of a
particular scheme.  `HeldRate` adapts any model of the interface in
model/base.py (its `flat_state` / `set_flat_state` and `step_angle`) to it.

A model whose hub torque is not linear in the state (it is quadratic
through the deflected inertia) but comes from the change of a hub momentum
quadratic in the state offers `momentum_form` and `finish_held_step`: then
the step that ends an interval is a product too, its momentum change a
quadratic form in the interval's starting state.  Each k-step advance is
one matrix-vector product (`_Plan`): the end state, the tip after every
step (for the validity check) and, with a finish, that form, stacked.

Not covered, stepped one by one: the torque drive (the hub rate is part of
its state and the spin terms go with its square, so that step is not linear
in the state), a step across a trajectory knot (the hub accelerates), and
the first step at a new rate.

A model whose held step is not affine at all (`held_linear` False: the
large-deflection beam) is always stepped one by one.

Which way a stretch goes is a fixed rule on the model's size, never a
timing, so a run takes the same arithmetic on any machine: no product for
a flat state with no unknowns (a rigid arm) or above MAX_PRODUCT_SIZE
(its dense powers cost size^3 a squaring at every new rate), and one only
where it counts fewer operations than the plain steps (`pays_off`): a
product is rows x size multiply-adds and PRODUCT_CALL for the call, a
plain step is counted as STEP_WORTH of them (an interpreted step's cost,
measured once: docs/realtime.md).  The engine's held stretches
(`HeldRate.advance`) and a whole profile's run (`drive_profile`, what
`methods.simulate` runs) follow the one rule.
"""
from __future__ import annotations

import bisect
import math

from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.gauss_legendre import stage_times
import numpy as np
from scipy import sparse


class Transition:
    """An affine one-step map y -> A y + G s, and its k-step powers."""

    def __init__(self, matrix: np.ndarray, inputs: np.ndarray):
        self.matrix = np.ascontiguousarray(matrix, dtype=float)
        self.inputs = np.ascontiguousarray(inputs, dtype=float).reshape(len(matrix), -1)
        self._powers = {}

    @classmethod
    def probe(cls, step, size: int, n_inputs: int = 0) -> 'Transition':
        """
        Build the map from `step(y, s) -> y_next`, which must be affine in y and s.

        A constant part of the step (a load that does not depend on y or s)
        becomes one more input column, with s = 1 for it: `advance` expects
        the caller's inputs followed by that 1.
        """
        zero_y, zero_s = np.zeros(size), np.zeros(n_inputs)
        constant = np.asarray(step(zero_y, zero_s), dtype=float)
        matrix = np.empty((size, size))
        for i in range(size):
            unit = zero_y.copy()
            unit[i] = 1.0
            matrix[:, i] = step(unit, zero_s) - constant
        inputs = np.empty((size, n_inputs + 1))
        for j in range(n_inputs):
            unit = zero_s.copy()
            unit[j] = 1.0
            inputs[:, j] = step(zero_y, unit) - constant
        inputs[:, n_inputs] = constant
        return cls(matrix, inputs)

    @property
    def size(self) -> int:
        return len(self.matrix)

    def power(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """
        (A^k, sum_{i<k} A^i G): k steps with inputs held, cached per k.

        By repeated squaring, so a long interval costs log2(k) dense products.
        """
        if k not in self._powers:
            phi, summed = np.eye(self.size), np.zeros_like(self.inputs)
            square, square_sum = self.matrix, self.inputs    # A^m and its sum, m = 2^bit
            remaining = k
            while remaining:
                if remaining & 1:
                    summed = square @ summed + square_sum
                    phi = square @ phi
                remaining >>= 1
                if remaining:
                    square_sum = square @ square_sum + square_sum
                    square = square @ square
            self._powers[k] = (phi, summed)
        return self._powers[k]

    def advance(self, y: np.ndarray, k: int, inputs=(1.0,)) -> np.ndarray:
        """Return the flat state after k steps from y with the inputs held."""
        phi, summed = self.power(k)
        return phi @ y + summed @ np.asarray(inputs, dtype=float)

    def readout(self, row: np.ndarray, k: int, inputs=(1.0,)) -> tuple[np.ndarray, np.ndarray]:
        """
        (R, r): R @ y + r are the values of the linear output `row` after steps 1..k.

        Lets a check that must see every step (validity) look at the skipped
        steps with one product instead of k.
        """
        key = ('readout', k, row.tobytes(), tuple(inputs))
        if key not in self._powers:
            s = np.asarray(inputs, dtype=float)
            rows = np.empty((k, self.size))
            offsets = np.empty(k)
            current, offset = np.asarray(row, dtype=float), 0.0
            g = self.inputs @ s
            for i in range(k):
                # row A^(i+1) and row sum_{m<=i} A^m g
                offset = offset + float(current @ g)
                current = current @ self.matrix
                rows[i], offsets[i] = current, offset
            self._powers[key] = (rows, offsets)
        return self._powers[key]


# Largest flat state (both levels of the beam's unknowns) advanced by a dense product.
MAX_PRODUCT_SIZE = 320
# a plain step, and the fixed cost of one numpy product, counted in the
# multiply-adds of a dense product (benchmarks/product_rule.py)
STEP_WORTH = 150000
PRODUCT_CALL = 10000
PAYS_OFF_MARGIN = 0.5   # a product is taken when it counts under this share of the steps
# held stretches of a profile run at least this long go by products (the map is built per rate)
PATH_MIN_STEPS = 64
PATH_BLOCK = 16


def product_size(model) -> int:
    """Give the length of the model's flat state: what a product multiplies."""
    return 2 * model.unknowns


def takes_products(model) -> bool:
    """Tell whether the model's held stretches may go as products at all (module docstring)."""
    return model.held_linear and 0 < product_size(model) <= MAX_PRODUCT_SIZE


def pays_off(multiply_adds: int, products: int, steps: int) -> bool:
    """Tell whether `products` products of `multiply_adds` in all beat `steps` plain steps."""
    return multiply_adds + products * PRODUCT_CALL < PAYS_OFF_MARGIN * steps * STEP_WORTH


def plan_pays_off(size: int, k: int, finish: bool) -> bool:
    """Tell whether a k-step `_Plan` (one product) on a flat state of `size` beats k steps."""
    rows = size + k + (2 * size if finish else 0)
    return 0 < size <= MAX_PRODUCT_SIZE and k > 1 and pays_off(rows * size, 1, k)


def path_pays_off(size: int, stretch: int) -> bool:
    """
    Tell whether a profile run's held stretch of `stretch` steps goes by products.

    Its first step is a plain one (the jump onto the rate); every later one
    costs a product of the state and one of the momentum form
    (`HeldRate.follow`), and a call for its outputs.
    """
    count = stretch - 1
    return 0 < size <= MAX_PRODUCT_SIZE and stretch >= PATH_MIN_STEPS \
        and pays_off(2 * count * size * size, count, count)


def finishes(model) -> bool:
    """Tell whether the model can give the outputs of a step taken by the product."""
    return model.momentum_form is not None and model.finish_held_step is not None


class HeldRate:
    """
    Several steps of a model whose hub turns at one rate (model units).

    The beam's flat state goes through a `Transition` probed from the
    model's own `step_angle`, or the model's own `transition(rate)` where
    it offers one (the same map, built without a step per unknown); the
    hub angle is advanced by the caller's own
    arithmetic (`angles`), so it is bit for bit what single steps give.
    Valid only once the state's last step already ran at this rate.
    """

    def __init__(self, model, state, rate: float):
        self.model, self.rate = model, float(rate)
        base = model.flat_state(state)
        self.size = len(base)
        self.tip_row = model.tip_row()
        self._plans = {}
        # the model's own map is far cheaper than probing it a step per unknown
        self.transition = model.transition(self.rate, state) if model.transition is not None \
            else _probed(model, state, self.rate, self.size)
        # One real step of the state itself must agree: a model that would
        # change its step here (a refactor pending, a state-dependent term the
        # probe cannot see) is not linear here, and is stepped one by one.
        check = state.copy()
        model.step_angle(check, state.theta + (state.theta - state.theta_prev))
        expected = model.flat_state(check)
        got = self.transition.advance(base, 1)
        scale = max(float(np.max(np.abs(expected), initial=0.0)), 1e-300)
        self.valid = bool(np.max(np.abs(got - expected), initial=0.0) <= 1e-9 * scale)
        self._momentum = None       # the model's momentum form at this rate, once asked for

    def momentum(self, y: np.ndarray) -> float:
        """
        Give the hub momentum of the flat state y at this rate, less its constant.

        Its change over held steps is their torques summed times the step
        (`momentum_form`), so a product's impulse needs its two ends only.
        """
        if self._momentum is None:
            q, linear = self.model.momentum_form(self.rate)
            self._momentum = (sparse.csr_matrix(q), linear)     # banded: O(size) a call
        q, linear = self._momentum
        return float(y @ (q @ y) + linear @ y)

    def _plan(self, k: int, finish: bool) -> '_Plan':
        """Give the k-step plan, built once per (k, finish) for this rate."""
        key = (k, finish)
        plan = self._plans.get(key)
        if plan is None:
            if len(self._plans) >= _PLANS:
                self._plans.pop(next(iter(self._plans)))
            plan = self._plans[key] = _Plan(self, k, finish)
        return plan

    def pays_off(self, k: int, finish: bool = False) -> bool:
        """Tell whether one k-step product beats k single steps on this model (counted)."""
        return self.valid and plan_pays_off(self.size, k, finish)

    def advance(self, state, k: int, angles, limit: float, finish: bool = False) -> bool:
        """
        Advance `state` k steps if the tip stays within `limit` at every one of them.

        `angles` = (theta_prev, theta) after them.  Returns False, the state
        untouched, if a step's tip deflection (model units) passes the limit
        or is not finite, so that the caller can find that step one by one.
        Without `finish` the state's torque is left as it was, for the one
        real step that ends a publish interval to compute; with it (models
        that offer `finish_held_step`) the last step is a product too and
        the model gives its torque from the change of the hub momentum.
        """
        plan = self._plan(k, finish)
        y = self.model.flat_state(state)
        z = plan.apply(y, limit)
        if z is None:
            return False
        self.model.set_flat_state(state, z[:self.size])
        state.theta_prev, state.theta = angles
        state.step += k
        if finish:
            change = float(y @ z[plan.form]) + plan.constant
            self.model.finish_held_step(state, z[plan.previous], change)
        return True

    def path(self, state, count: int) -> np.ndarray:
        """
        Give the flat states after 0..count steps from `state`, one a row.

        Cut into blocks of PATH_BLOCK steps: each block's first state comes
        from the one before by the block's power, the other states of all
        blocks at once by one step, a matrix product across the blocks.
        """
        y, transition = self.model.flat_state(state), self.transition
        block = min(count + 1, PATH_BLOCK)
        blocks = -(-(count + 1) // block)
        starts = np.empty((blocks, self.size))
        starts[0] = y
        jump, summed = transition.power(block)
        jump_load = summed @ np.ones(1)     # no inputs: the one column is the constant load
        for b in range(1, blocks):
            starts[b] = jump @ starts[b - 1] + jump_load
        path = np.empty((block, self.size, blocks))     # path[i, :, b]: after b * block + i steps
        path[0] = starts.T
        step, summed = transition.power(1)
        load = summed[:, :1]        # no inputs: the one column is the constant load
        for i in range(1, block):
            path[i] = step @ path[i - 1] + load
        return path.transpose(2, 0, 1).reshape(blocks * block, self.size)[:count + 1]

    def _root_readout(self, state) -> tuple[np.ndarray, float]:
        """(row, offset): the root moment of a flat state y is row @ y + offset (it is linear)."""
        if self.model.root_row is not None:
            return self.model.root_row(), 0.0
        model, scratch = self.model, state.copy()
        values = np.empty(self.size + 1)
        for i, unit in enumerate(np.vstack([np.zeros(self.size), np.eye(self.size)])):
            model.set_flat_state(scratch, unit)
            values[i] = model.root_moment(scratch)
        return values[1:] - values[0], float(values[0])

    def follow(self, state, count: int, tip, root, torque, theta) -> None:
        """
        Advance `state` `count` steps by `path`, the outputs of every step filled in.

        tip, root and theta get the levels after each step, torque each
        step's mean (from the hub momentum's change, `momentum_form`), so
        the model must finish its steps (`finishes`).  The state ends as
        the model's own steps leave it (`finish_held_step`).
        """
        model, h, r = self.model, self.model.time_step, self.rate
        path = self.path(state, count)
        row, offset = self._root_readout(state)
        root[:] = path[1:] @ row + offset
        tip[:] = path[1:] @ self.tip_row
        q, linear = model.momentum_form(r)
        # the form's constant drops out of every difference taken here
        momentum = np.einsum('ki,ki->k', path, path @ q) + path @ linear
        torque[:] = np.diff(momentum) / h
        theta[:] = state.theta + r * h * np.arange(1, count + 1)
        state.theta_prev = theta[-2] if count > 1 else state.theta
        state.theta = float(theta[-1])
        model.set_flat_state(state, path[-1])
        state.step += count
        model.finish_held_step(state, path[-2], momentum[-1] - momentum[-2])


_PLANS = 16     # k-step plans kept per held rate: spans repeat between output instants


class _Plan:
    """
    Everything k held steps give, as rows of one matrix on the starting flat state.

    z = matrix @ y + offset holds, one block after another: the state after
    k steps; the tip after each step (the validity check); with `finish`,
    the state after k - 1 steps and the momentum change's form.  The hub momentum is
    quadratic in the state, p(y) = y.Q y + l.y + p0 (`momentum_form`), so
    its change over the last step, p(y_k) - p(y_{k-1}), is a quadratic form
    in the starting state, y.(Q' y + l') + c, whose rows Q' and offset l'
    ride in the same product.
    """

    def __init__(self, held: HeldRate, k: int, finish: bool):
        transition, size = held.transition, held.size
        one = (1.0,)
        phi, summed = transition.power(k)
        end = summed @ np.asarray(one)
        rows, offsets = transition.readout(held.tip_row, k)
        blocks, shifts = [phi, rows], [end, offsets]
        self.tips = slice(size, size + k)
        if finish:
            phi_prev, summed_prev = transition.power(k - 1) if k > 1 else \
                (np.eye(size), np.zeros_like(transition.inputs))
            start = summed_prev @ np.asarray(one)
            q, line = held.model.momentum_form(held.rate)
            q = 0.5 * (q + q.T)
            form = phi.T @ q @ phi - phi_prev.T @ q @ phi_prev
            linear = (2.0 * q @ end + line) @ phi - (2.0 * q @ start + line) @ phi_prev
            self.constant = float(end @ q @ end + line @ end - start @ q @ start - line @ start)
            base = size + k
            self.previous = slice(base, base + size)
            self.form = slice(base + size, base + 2 * size)
            blocks += [phi_prev, form]
            shifts += [start, linear]
        self.matrix = np.ascontiguousarray(np.vstack(blocks))
        self.offset = np.concatenate(shifts)

    def apply(self, y: np.ndarray, limit: float) -> np.ndarray | None:
        """Give z for the starting state y; None if a step's |tip| passes `limit` (or NaN)."""
        z = self.matrix @ y
        z += self.offset
        tips = z[self.tips]
        # two reductions: negated tip rows would cost more in a long span's product
        return z if tips.max() <= limit and tips.min() >= -limit else None


def _probed(model, state, rate: float, size: int) -> Transition:
    """Probe the map of one step at the held `rate` from the model's own `step_angle`."""
    scratch = state.copy()
    dt = model.time_step
    # the hub angle matters only through its differences: probe at rest angle
    theta0, theta1, theta2 = 0.0, rate * dt, 2.0 * rate * dt

    def step(y, _inputs):
        scratch.theta_prev, scratch.theta = theta0, theta1
        model.set_flat_state(scratch, y)
        model.step_angle(scratch, theta2)
        return model.flat_state(scratch)

    return Transition.probe(step, size)


class ProfileRun:
    """What `drive_profile` gives: the outputs at every level, and the final state."""

    def __init__(self, tip, root, torque, theta, state, linear_steps):
        self.tip, self.root, self.torque, self.theta = tip, root, torque, theta
        self.state, self.linear_steps = state, linear_steps


def drive_profile(model, profile, steps: int, progress=None) -> ProfileRun:
    """
    Drive `model` from rest through the hub angle `profile` (model units) for `steps` steps.

    Gives the tip deflection, root moment, hub torque and angle at every
    level.  A model with `step_rates` splits a step at the profile's
    velocity jumps inside it, takes a step where the profile is not steady
    at its stage times (split at the breakpoints: `pieces_of_step`), and
    its held stretches go by products where
    `path_pays_off` (the module's rule); its torque at a level is the mean
    of the steps on either side.  Any other model steps to the profile's
    angle at every step end and gives the torque at each step's start.
    The torque at the last level needs a level beyond the run: NaN.
    """
    if model.step_rates is None:
        return _angle_steps(model, profile, steps, progress)
    h = model.time_step
    state = model.initial_state()
    tip, root, theta = np.empty(steps + 1), np.empty(steps + 1), np.empty(steps + 1)
    mean = np.full(steps + 1, np.nan)
    tip[0], root[0], theta[0] = model.tip_deflection(state), model.root_moment(state), 0.0
    rates, split = plan_steps(profile, h, steps)
    every = max(1, steps // 20)
    lengths = _held_lengths(rates)
    products = finishes(model) and model.held_linear
    size, linear = len(model.flat_state(state)), 0
    plain_until = 0         # a stretch whose map failed its check goes step by step
    j = 0
    while j < steps:
        mean[j] = model.step_rates(state, split[j] if j in split else ((h, float(rates[j])),))
        tip[j + 1], root[j + 1] = model.tip_deflection(state), model.root_moment(state)
        theta[j + 1] = state.theta
        stretch = int(lengths[j])           # this step and the later ones at its rate
        if products and j >= plain_until and path_pays_off(size, stretch):
            held, count = HeldRate(model, state, model.rate(state)), stretch - 1
            if held.valid:
                held.follow(state, count, tip[j + 2:j + 2 + count], root[j + 2:j + 2 + count],
                            mean[j + 1:j + 1 + count], theta[j + 2:j + 2 + count])
                linear += count
                j += count
            else:
                plain_until = j + stretch
        j += 1
        if progress is not None and j % every == 0:
            progress(j / steps)
    # the torque at a level from the means of the steps on either side of it
    torque = np.full(steps + 1, np.nan)
    torque[0] = mean[0]
    torque[1:steps] = 0.5 * (mean[:steps - 1] + mean[1:steps])
    return ProfileRun(tip, root, torque, theta, state, linear)


def _angle_steps(model, profile, steps, progress) -> ProfileRun:
    """`drive_profile` for a model that steps to a prescribed angle (no `step_rates`)."""
    angles = profile.angle(np.arange(1, steps + 1) * model.time_step)
    state = model.initial_state()
    tip, torque, root = np.empty(steps + 1), np.empty(steps + 1), np.empty(steps + 1)
    tip[0], root[0] = model.tip_deflection(state), model.root_moment(state)
    every = max(1, steps // 20)
    for j in range(steps):
        torque[j] = model.step_angle(state, angles[j])
        tip[j + 1] = model.tip_deflection(state)
        root[j + 1] = model.root_moment(state)
        if progress is not None and j % every == 0:
            progress(j / steps)
    torque[steps] = np.nan
    return ProfileRun(tip, root, torque, np.concatenate([[0.0], angles]), state, 0)


def plan_steps(profile, h: float, steps: int) -> tuple[np.ndarray, dict]:
    """
    Give (rates, split): how each of a run's steps of `h` takes the profile.

    rates[j] is the rate that turns the hub by the profile's angle over
    step j, held over it, NaN where the step is not held: those are in
    `split`, step -> its pieces (`pieces_of_step`), the steps across a
    velocity jump and the steps where the profile is not steady.
    """
    jumps = sorted(t for t, dv in profile.jumps() if dv != 0.0)
    rates = np.diff(profile.angle(np.arange(steps + 1) * h)) / h
    split = {}
    for t in jumps:
        j = int(math.floor(t / h))
        if 0 <= j < steps and j * h < t < (j + 1) * h:
            split[j] = pieces_of_step(profile, j * h, (j + 1) * h, jumps)
    breaks = sorted(set(profile.breakpoints()) | set(jumps))
    curved = _curved_steps(profile, breaks, h, steps)
    split.update(zip(curved, _smooth_pieces(
        profile, [_cuts(j * h, (j + 1) * h, breaks) for j in curved])))
    if split:
        rates[np.fromiter(split, dtype=int)] = np.nan
    return rates, split


def _cuts(start: float, end: float, marks: list) -> list:
    """Give [start, the sorted `marks` strictly inside (start, end), end]."""
    return [start] + marks[bisect.bisect_right(marks, start):bisect.bisect_left(marks, end)] \
        + [end]


def _smooth_pieces(profile, spans: list) -> list:
    """
    Give the pieces of each span of cuts, a smooth piece where the profile is not steady.

    Sampled for all spans at once: one call of the profile's angle at every
    cut, one of its rate and one of its acceleration at every smooth
    piece's stage times (`stage_times`), so a ramp of many steps costs
    three calls rather than five a step.
    """
    if not spans:
        return []
    cuts = np.concatenate(spans)
    angles = profile.angle(cuts)
    bent = [[not profile.steady(0.5 * (a + b)) for a, b in zip(c[:-1], c[1:])] for c in spans]
    first = np.cumsum([0] + [len(c) for c in spans[:-1]])     # each span's first cut
    ends = np.array([(f + k, f + k + 1) for f, curved in zip(first, bent)
                     for k, smooth in enumerate(curved) if smooth], dtype=int).reshape(-1, 2)
    start, end = cuts[ends[:, 0]], cuts[ends[:, 1]]
    times = stage_times(start, end)
    rate = np.broadcast_to(profile.velocity(times), times.shape)
    acceleration = np.broadcast_to(profile.acceleration(times), times.shape)
    turn = angles[ends[:, 1]] - angles[ends[:, 0]]
    sampled = iter([SmoothPiece(float(end[i] - start[i]), float(turn[i]), tuple(
        (float(r), float(a)) for r, a in zip(rate[i], acceleration[i])))
        for i in range(len(ends))])
    return [[next(sampled) if smooth else
             (c[k + 1] - c[k], (angles[f + k + 1] - angles[f + k]) / (c[k + 1] - c[k]))
             for k, smooth in enumerate(curved)]
            for f, c, curved in zip(first, spans, bent)]


def pieces_of_step(profile, start: float, end: float, jumps, smooth: bool = False) -> list:
    """
    Split the step [start, end] at the profile's velocity jumps inside it.

    Each piece holds the rate that turns the hub by the profile's angle over
    it; with `smooth` (jumps then holds the breakpoints too) a piece where
    the profile is not steady is a gauss_legendre.SmoothPiece instead, its
    motion at the stage times, so that a smooth stretch keeps fourth order.
    """
    cuts = _cuts(start, end, jumps)
    if smooth:
        return _smooth_pieces(profile, [cuts])[0]
    angles = profile.angle(np.asarray(cuts))
    return [(b - a, (angles[k + 1] - angles[k]) / (b - a))
            for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:]))]


def _curved_steps(profile, breaks, h: float, steps: int) -> list:
    """Give the steps of a run that the profile is not steady over somewhere (sorted)."""
    found = set()
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b > a and not profile.steady(0.5 * (a + b)):
            first, last = int(math.floor(a / h)), int(math.ceil(b / h))
            found.update(range(max(first, 0), min(last, steps)))
    return sorted(found)


def _held_lengths(rates: np.ndarray) -> np.ndarray:
    """
    For each step, how many steps from it on hold one and the same rate.

    `rates` as `plan_steps` gives them (NaN: a step not held).  Rates
    sampled from a profile's angles differ in the last digits along a held
    stretch; differences below 1e-9 of the largest rate are rounding.
    """
    steps = len(rates)
    if steps == 0:
        return np.ones(0, dtype=int)
    tol = 1e-9 * max(float(np.nanmax(np.abs(rates), initial=0.0)), 1e-300)
    # a stretch ends where a step's rate differs from the next one's (nan compares
    # False: split steps end one); each step counts the steps to its stretch's end
    ends = np.flatnonzero(~(np.abs(np.diff(rates)) <= tol))
    ends = np.append(ends, steps - 1)
    end_of = ends[np.searchsorted(ends, np.arange(steps))]
    return end_of - np.arange(steps) + 1
