"""
The peers' comparison scores every sample a run gives, and refuses a run with too few.

An adaptive-step peer (Exudyn) writes its samples where its steps fall, not
on the 1 ms grid; scoring only the grid's samples left 3 of 8000 and hid an
error of 0.86 % behind 0.12 % (issue 25).
"""
from flexbeam_sim.benchmarks import peers
import numpy as np
import pytest

REF_T = np.arange(int(round(peers.END / peers.GRID)) + 1) * peers.GRID
REF_TIP = 0.04 * np.sin(2.0 * np.pi * 0.3 * REF_T)


def test_samples_off_the_reference_grid_are_scored():
    t = np.linspace(0.0, peers.END, 8001) + 3.3e-5          # none on the 0.1 ms grid
    t = t[t <= peers.END]
    tip = 0.04 * np.sin(2.0 * np.pi * 0.3 * t)
    tip[4000] += 0.004                                      # one sample 10 % off the peak
    largest, rms = peers.errors(tip, t, REF_T, REF_TIP, 1e-3)
    assert largest == pytest.approx(0.1, rel=1e-4)
    assert 0.0 < rms < 0.01


def test_a_run_with_too_few_samples_is_refused():
    t = np.array([0.0, 4.0, 8.0])
    tip = 0.04 * np.sin(2.0 * np.pi * 0.3 * t)
    with pytest.raises(ValueError, match='3 samples.*too few'):
        peers.errors(tip, t, REF_T, REF_TIP, 1e-3)


def test_the_sample_times_must_lie_in_the_reference_span():
    t = np.linspace(0.0, peers.END + 1.0, 9001)
    with pytest.raises(ValueError, match='outside the reference'):
        peers.errors(np.zeros_like(t), t, REF_T, REF_TIP, 1e-3)
