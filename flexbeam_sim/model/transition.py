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

Whether the product beats stepping depends on the size of y and on k; a
dense product grows as size^2 and a banded solve as size, so `HeldRate`
measures both on the model at hand and takes the cheaper.
"""
from __future__ import annotations

import time

import numpy as np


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


_TIMED_STEPS = 5
PAYS_OFF_MARGIN = 0.5   # a product is taken when it costs under this share of the steps


def finishes(model) -> bool:
    """Tell whether the model can give the outputs of a step taken by the product."""
    return hasattr(model, 'momentum_form') and hasattr(model, 'finish_held_step')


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
        if hasattr(model, 'transition'):
            # the model builds its own map, far cheaper than probing; time a plain step
            self.transition = model.transition(self.rate)
            trial = state.copy()
            start = time.perf_counter()
            for _ in range(_TIMED_STEPS):
                model.step_angle(trial, trial.theta + (trial.theta - trial.theta_prev))
            self.step_cost = (time.perf_counter() - start) / _TIMED_STEPS
        else:
            start = time.perf_counter()
            self.transition = _probed(model, state, self.rate, self.size)
            self.step_cost = (time.perf_counter() - start) / (self.size + 1)
        # One real step of the state itself must agree: a model that would
        # change its step here (a refactor pending, a state-dependent term the
        # probe cannot see) is not linear here, and is stepped one by one.
        check = state.copy()
        model.step_angle(check, state.theta + (state.theta - state.theta_prev))
        expected = model.flat_state(check)
        got = self.transition.advance(base, 1)
        scale = max(float(np.max(np.abs(expected), initial=0.0)), 1e-300)
        self.valid = bool(np.max(np.abs(got - expected), initial=0.0) <= 1e-9 * scale)

    def _plan(self, k: int, finish: bool) -> '_Plan':
        """Give the k-step plan, built once per (k, finish) for this rate."""
        key = (k, finish)
        plan = self._plans.get(key)
        if plan is None:
            if len(self._plans) >= _PLANS:
                self._plans.pop(next(iter(self._plans)))
            plan = self._plans[key] = _Plan(self, k, finish)
        return plan

    def product_cost(self, k: int, finish: bool = False) -> float:
        """Measured wall seconds of one k-step advance with its validity readout."""
        plan = self._plan(k, finish)
        y = np.zeros(self.size)
        repeats = 20
        start = time.perf_counter()
        for _ in range(repeats):
            plan.apply(y, 1.0)
        return (time.perf_counter() - start) / repeats

    def pays_off(self, k: int, finish: bool = False) -> bool:
        """Tell whether one k-step product beats k single steps on this model (measured)."""
        # a clear margin, so that two runs of one setup decide alike
        return self.valid and k > 1 \
            and self.product_cost(k, finish) < PAYS_OFF_MARGIN * k * self.step_cost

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
