"""The matrix pencil finds known modes in a sum of damped sinusoids with noise."""
import math

from flexbeam_sim.identify.modal import estimate_modes
from flexbeam_sim.identify.modal import noise_level
import numpy as np
import pytest


def signal(t, modes, offset=0.0):
    return offset + sum(a * math.e ** (-z * 2 * math.pi * f * t)
                        * np.cos(2 * math.pi * f * math.sqrt(1 - z * z) * t + phase)
                        for f, z, a, phase in modes)


def test_two_modes_and_an_offset_in_noise():
    dt = 0.01
    t = np.arange(400) * dt
    modes = [(1.43, 0.004, 0.02, 0.3), (8.9, 0.01, 0.003, 1.1)]
    y = signal(t, modes, offset=5e-5) + np.random.default_rng(1).normal(0, 1e-4, t.size)
    found = estimate_modes(y, dt)
    assert len(found) == 2
    for (f, z, a, _), m in zip(modes, found):
        damped = f * math.sqrt(1 - z * z)
        assert m.frequency == pytest.approx(damped, rel=1e-3)
        assert m.damping == pytest.approx(z, abs=2e-3)
        assert m.amplitude == pytest.approx(a, rel=0.05)


def test_noise_alone_gives_no_mode_and_its_level():
    y = np.random.default_rng(2).normal(0, 1e-4, 300)
    assert noise_level(y) == pytest.approx(1e-4, rel=0.2)
    assert estimate_modes(y, 0.01) == []
