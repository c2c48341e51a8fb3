"""
The intervals are checked against the cost itself (identify/fit.py, widened_by_the_cost).

Synthetic costs of known shape stand for the simulator's: a cost as the
covariance claims leaves the deviations as they are; a flatter one, one
whose minimum lies off the fit, or one that does not rise widens them.
"""
import math

from flexbeam_sim.identify.fit import widened_by_the_cost
from flexbeam_sim.identify.fit import Z99
import numpy as np
import pytest

# two parameters correlated at 0.9, deviations 0.02 and 0.05
STD = np.array([0.02, 0.05])
RHO = 0.9
COVARIANCE = np.outer(STD, STD) * np.array([[1.0, RHO], [RHO, 1.0]])
SCALE = 1.7


def quadratic(hessian, centre=np.zeros(2)):
    """Give rise(step) of 0.5 (d - c)^T H (d - c) - 0.5 c^T H c: the cost less the fit's."""
    return lambda step: 0.5 * ((step - centre) @ hessian @ (step - centre)
                               - centre @ hessian @ centre)


CLAIMED = SCALE * np.linalg.inv(COVARIANCE)     # the curvature the covariance stands for


def test_a_cost_as_the_covariance_claims_leaves_the_deviations():
    std = widened_by_the_cost(quadratic(CLAIMED), COVARIANCE, STD, SCALE, [True, True])
    assert std == pytest.approx(STD, rel=1e-12)


def test_a_flatter_cost_along_the_profile_widens_the_interval():
    # half the claimed curvature: the interval is sqrt(2) wider. Moving parameter 0 alone
    # (the others held) the cost still rises 2.6 times too much: the check must follow
    # the correlation, as a profile does
    std = widened_by_the_cost(quadratic(CLAIMED / 2), COVARIANCE, STD, SCALE, [True, False])
    assert std[0] == pytest.approx(STD[0] * math.sqrt(2.0), rel=1e-12)
    assert std[1] == STD[1]           # not checked (an offset): as it was
    alone = 0.5 * (Z99 * STD[0]) ** 2 * CLAIMED[0, 0] / 2
    assert alone > 2.5 * 0.5 * Z99 ** 2 * SCALE


def test_a_minimum_off_the_fit_widens_the_interval_to_cover_it():
    # the cost's minimum one claimed deviation of parameter 0 away, along its profile
    centre = COVARIANCE[:, 0] / COVARIANCE[0, 0] * STD[0]
    std = widened_by_the_cost(quadratic(CLAIMED, centre), COVARIANCE, STD, SCALE, [True, True])
    # the parabola's lowest point at 1 / Z99 of the half-width, the width as claimed
    assert std[0] == pytest.approx(STD[0] * (1.0 + 1.0 / Z99), rel=1e-9)


def test_a_cost_that_does_not_rise_leaves_the_parameter_unidentified():
    flat = widened_by_the_cost(lambda step: 0.0, COVARIANCE, STD, SCALE, [True, True])
    assert np.all(np.isinf(flat))


def test_a_steeper_cost_never_narrows_the_interval():
    std = widened_by_the_cost(quadratic(4 * CLAIMED), COVARIANCE, STD, SCALE, [True, True])
    assert std == pytest.approx(STD, rel=1e-12)
