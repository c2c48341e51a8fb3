"""
The 2-stage Gauss-Legendre Runge-Kutta scheme for M x'' + D x' + K x = f.

Fourth order, A-stable, and it keeps every quadratic invariant of the
system it integrates, so a linear system's energy is kept to rounding.
For a linear system with constant coefficients over a step the scheme is
the (2,2) Pade approximant of the exponential:

    z1 = z0 + h P(-hL)^-1 (L z0 + F),   P(s) = 1 + s/2 + s^2/12,  z = (x, x').

P(-s) has the complex roots s = 3 +- i sqrt(3), so P^-1 = 2 Re[alpha (1 - a s)^-1]
with a = 1/(3 + i sqrt(3)) and alpha = 1/2 + i sqrt(3)/2: one complex
solve per step.  Written for the second-order system it is one banded
solve of the size of x with the matrix M + a h D + (a h)^2 K.
"""
from __future__ import annotations

from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np
from scipy import sparse
from scipy.linalg import lapack

A = 1.0 / complex(3.0, math.sqrt(3.0))      # 1/root of 1 - s/2 + s^2/12
ALPHA = complex(0.5, 0.5 * math.sqrt(3.0))  # residue weight: 2 Re(ALPHA) = 1
# The scheme as a Runge-Kutta tableau on [0, 1], for coefficients that change within a
# step (`SmoothPiece`): its stage times, its matrix and (both 1/2) its weights.
NODES = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)
BUTCHER = ((0.25, 0.25 - math.sqrt(3.0) / 6.0), (0.25 + math.sqrt(3.0) / 6.0, 0.25))
WEIGHTS = (0.5, 0.5)


def stage_times(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Give the times a smooth piece is sampled at, a row per piece: start, stages, end."""
    h = end - start
    return np.column_stack([start, start + NODES[0] * h, start + NODES[1] * h, end])


class SmoothPiece(NamedTuple):
    """
    A stretch of a step over which the hub's angle is prescribed as a smooth function.

    `motion` holds the hub's rate and acceleration at the piece's start,
    at its two stage times (`NODES`) and at its end, the ends as its own one-sided
    limits (a jump onto its start rate is an impulse, as a held piece's
    rate); `angle` is the turn over it.  A step made of such pieces keeps
    the scheme's fourth order where the rate is not held over the step.
    """

    duration: float
    angle: float
    motion: tuple       # 4 times (start, stage 1, stage 2, end) x (rate, acceleration)

    @property
    def start_rate(self) -> float:
        return self.motion[0][0]

    @property
    def end_rate(self) -> float:
        return self.motion[3][0]

    @classmethod
    def of(cls, t0: float, t1: float, angle, derivatives) -> 'SmoothPiece':
        """
        Sample a smooth stretch from t0 to t1: angle(t), derivatives(t) -> (rate, accel.).

        Both are called once, on an array of the times (elementwise functions):
        a ramp is sampled at every one of its steps, and one call per time
        would cost more than the step itself.
        """
        times = stage_times(np.array([t0]), np.array([t1]))[0]
        ends = angle(times[[0, 3]])
        rate, acceleration = derivatives(times)
        rate, acceleration = np.broadcast_to(rate, 4), np.broadcast_to(acceleration, 4)
        return cls(t1 - t0, float(ends[1] - ends[0]),
                   tuple((float(r), float(a)) for r, a in zip(rate, acceleration)))

    def scaled(self, time_scale: float) -> 'SmoothPiece':
        """Give the piece with its time in units of 1/time_scale s (the model's units)."""
        s = time_scale
        return SmoothPiece(self.duration / s, self.angle, tuple(
            tuple(value * s ** (k + 1) for k, value in enumerate(row)) for row in self.motion))


def band_layout(matrix, lower: int, upper: int) -> np.ndarray:
    """
    Lay out a square (dense or sparse) matrix for LAPACK gbtrf: A[i, j] at ab[l+u+i-j, j].

    In Fortran order, as LAPACK takes it, so that the layout and what is
    computed from it reach LAPACK without a transposing copy.
    """
    if sparse.issparse(matrix):
        coo = sparse.coo_matrix(matrix)
        ab = np.zeros((2 * lower + upper + 1, coo.shape[0]), dtype=coo.dtype, order='F')
        np.add.at(ab, (lower + upper + coo.row - coo.col, coo.col), coo.data)
        return ab
    n = matrix.shape[0]
    ab = np.zeros((2 * lower + upper + 1, n), dtype=matrix.dtype, order='F')
    for k in range(-lower, upper + 1):
        d = np.diagonal(matrix, k)
        j = np.arange(max(k, 0), max(k, 0) + len(d))
        ab[lower + upper - k, j] = d
    return ab


def bandwidth(matrix) -> int:
    """Largest |i - j| with a nonzero entry (dense or sparse matrix)."""
    rows, cols = matrix.nonzero()
    return int(np.max(np.abs(rows - cols))) if rows.size else 0


class ComplexBandedLU:
    """
    LU factors of a complex banded matrix given in band layout (zgbtrf).

    With `overwrite` the factors take the place of `ab` (a Fortran-ordered
    complex array the caller gives up), which saves LAPACK's copy of it.
    """

    def __init__(self, ab: np.ndarray, width: int, overwrite: bool = False):
        lu, piv, info = lapack.zgbtrf(ab, width, width, overwrite_ab=overwrite)
        if info != 0:
            raise np.linalg.LinAlgError(f'stage matrix is singular (LAPACK zgbtrf info={info})')
        self.width, self._lu, self._piv = width, lu, piv

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x, info = lapack.zgbtrs(self._lu, self.width, self.width, rhs, self._piv)
        if info != 0:
            raise np.linalg.LinAlgError(f'stage solve failed (LAPACK zgbtrs info={info})')
        return x


def stage_matrix(mass_ab, damping_ab, stiffness_ab, h: float) -> np.ndarray:
    """Band layout of M + a h D + (a h)^2 K (damping_ab may be None), a new complex array."""
    ah = A * h
    ab = mass_ab + (ah * ah) * stiffness_ab
    if damping_ab is not None:
        ab += ah * damping_ab
    return ab


def step_update(h: float, x_rate, omega):
    """
    (dx, dx') from the complex stage solution omega, given x' at the start.

    xi = h x'0 + a h omega is the position part of the complex stage
    unknown; the real update is 2 Re(alpha xi), 2 Re(alpha omega), which
    is h x'0 + Re(2 alpha a h omega) since 2 Re(alpha) = 1.  For a matrix
    of states both real parts come from one product of omega's (real,
    imaginary) pairs with a 2 x 2 matrix; for one state (a vector or a
    number) two complex products cost less than that product's set-up.
    """
    omega = np.asarray(omega)
    if omega.ndim <= 1:
        return h * x_rate + (2.0 * ALPHA * A * h * omega).real, (2.0 * ALPHA * omega).real
    pairs = np.ascontiguousarray(omega).view(float).reshape(*omega.shape, 2)
    parts = pairs @ _update_weights(h)
    return h * x_rate + parts[..., 0], parts[..., 1]


@lru_cache(maxsize=16)
def _update_weights(h: float) -> np.ndarray:
    """Give W with (Re, Im) of omega @ W = (Re(2 alpha a h omega), Re(2 alpha omega)), per h."""
    position, rate = 2.0 * ALPHA * A * h, 2.0 * ALPHA
    weights = np.array([[position.real, rate.real], [-position.imag, -rate.imag]])
    weights.flags.writeable = False
    return weights


def phase_error_per_period(frequency: float, h: float) -> float:
    """
    Relative frequency error of the scheme on x'' + w^2 x = 0 (no damping).

    |R(i w h)| = 1 and arg R = 2 atan(wh/2 / (1 - (wh)^2/12)); the scheme
    rings at arg R / h, slightly slower than w.
    """
    s = frequency * h
    return 2.0 * math.atan2(0.5 * s, 1.0 - s * s / 12.0) / s - 1.0
