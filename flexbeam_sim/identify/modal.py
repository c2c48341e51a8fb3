"""
Modal frequencies and damping from a free vibration: the matrix pencil method.

The free vibration after a maneuver is a sum of damped sinusoids and an
offset.  Sampled at a fixed period it is y[n] = sum c_k z_k^n; the matrix
pencil (Hua and Sarkar, 1990) finds the z_k from the shift between two
Hankel blocks of the samples, after the SVD has cut the noise subspace
off.  z = exp(s dt) gives each mode's frequency and damping ratio.  It is
a subspace method, as ERA: no starting guess, no iteration.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

MAX_MODES = 4
# a singular value counts as signal above this multiple of the noise's largest
NOISE_MARGIN = 2.0


@dataclass(frozen=True)
class Mode:
    frequency: float    # Hz, damped
    damping: float      # ratio
    amplitude: float    # at the window's start, in the signal's unit

    @property
    def period(self) -> float:
        return 1.0 / self.frequency


def noise_level(y: np.ndarray) -> float:
    """
    Estimate the white noise of a smooth signal from its second differences.

    For white noise of deviation s the second difference has deviation
    s sqrt(6); a signal sampled well above its frequencies adds little.  The
    median absolute deviation keeps the edges of a maneuver out.
    """
    d = np.diff(np.asarray(y, dtype=float), 2)
    if d.size < 3:
        return 0.0
    mad = np.median(np.abs(d - np.median(d)))
    return float(1.4826 * mad / math.sqrt(6.0))


def estimate_modes(y: np.ndarray, dt: float, noise: float | None = None,
                   max_modes: int = MAX_MODES) -> list[Mode]:
    """
    Return the modes of uniformly sampled free vibration y (period dt), lowest first.

    Only modes whose amplitude stands out of the noise (three times it) and
    below 0.8 of the Nyquist frequency are returned.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < 12:
        return []
    noise = noise_level(y) if noise is None else noise
    pencil = n // 3
    rows = n - pencil
    hankel = np.lib.stride_tricks.sliding_window_view(y, pencil + 1)[:rows]
    _, values, vh = np.linalg.svd(hankel, full_matrices=False)
    floor = NOISE_MARGIN * noise * (math.sqrt(rows) + math.sqrt(pencil + 1))
    order = int(np.sum(values > floor))
    order = max(1, min(order, 2 * max_modes + 1, pencil - 1))
    v = vh[:order].conj().T
    poles = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    vandermonde = poles[None, :] ** np.arange(n)[:, None]
    coefficients = np.linalg.lstsq(vandermonde, y.astype(complex), rcond=None)[0]
    modes = []
    nyquist = 0.5 / dt
    for z, c in zip(poles, coefficients):
        if z.imag <= 1e-12 or abs(z) == 0.0:
            continue        # the offset, a real decay, or the conjugate of a mode kept
        s = np.log(z) / dt
        frequency = s.imag / (2.0 * math.pi)
        amplitude = 2.0 * abs(c)
        if frequency > 0.8 * nyquist or amplitude < 3.0 * noise:
            continue
        modes.append(Mode(float(frequency), float(-s.real / abs(s)), float(amplitude)))
    return sorted(modes, key=lambda m: m.frequency)


def uniform_stretch(t: np.ndarray, y: np.ndarray, start: float):
    """
    Give the longest stretch from `start` on sampled at one period (no sample missing).

    Returns (t, y, period); empty arrays if fewer than three samples.
    """
    keep = t >= start
    t, y = t[keep], y[keep]
    if t.size < 3:
        return t, y, 0.0
    period = float(np.median(np.diff(t)))
    breaks = np.nonzero(np.diff(t) > 1.5 * period)[0]
    edges = np.concatenate([[-1], breaks, [t.size - 1]])
    lengths = np.diff(edges)
    best = int(np.argmax(lengths))
    lo, hi = edges[best] + 1, edges[best + 1] + 1
    return t[lo:hi], y[lo:hi], period
