"""
Spin up smoothly, hold the rate, and measure the in-plane frequency from the tip.

The scene is the thesis beam with centrifugal stiffening on a hub of radius
0, spun up to mu = Omega sqrt(rho A L^4 / EI) along a smooth (1 - cos)
rate profile sent as a trajectory of positions and velocities every
`knot` seconds (cubic between them, as joint_trajectory_controller
interpolates).  The trajectory starts `offset` steps after
t = 0, so its knots fall differently against the model's steps.  After
the spin-up the rate is held and the first in-plane frequency is read off
the tip deflection (the largest spectral peak near it, Hann window).

The result holds that frequency, the one counting zero crossings reads,
the model's own at the held spin and the spin the step matrix was last
factored at.  No ROS here: benchmarks/spin_hold.py prints it against the
published reference; the tests of the stiffened scene and of the accuracy
target run it.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
import math

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.trajectory import build_profile
import numpy as np
from scipy.optimize import minimize_scalar


def stiffened_scene(hub_radius: float = 0.0):
    """Give the fast_spin scene (thesis beam, stiffening) on a hub of the given radius."""
    scene = load_scene('scenes/fast_spin.yaml')
    return replace(scene, beam=replace(scene.beam, hub_radius=hub_radius))


def spin_unit(beam) -> float:
    """Give sqrt(rho A L^4 / EI), s: mu = Omega times this."""
    return math.sqrt(beam.density * beam.area * beam.length ** 4
                     / (beam.youngs_modulus * beam.second_moment))


def peak_frequency(y, dt: float, low: float, high: float) -> float:
    """Give the frequency (rad/s) of the largest spectral peak of y within [low, high]."""
    y = np.asarray(y, dtype=float) - np.mean(y)
    t = np.arange(len(y)) * dt
    window = np.hanning(len(y))

    def minus_power(w):
        return -abs(np.sum(window * y * np.exp(-1j * w * t)))
    grid = np.linspace(low, high, 400)
    i = int(np.argmin([minus_power(w) for w in grid]))
    bracket = (grid[max(i - 1, 0)], grid[i], grid[min(i + 1, len(grid) - 1)])
    return float(minimize_scalar(minus_power, bracket=bracket, tol=1e-12).x)


def zero_crossing_frequency(y, dt: float) -> float:
    """Give the frequency (rad/s) that counting zero crossings of y reads (any mode)."""
    y = np.asarray(y, dtype=float) - np.mean(y)
    i = np.where(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    crossings = i + y[i] / (y[i] - y[i + 1])
    return math.pi * (len(crossings) - 1) / ((crossings[-1] - crossings[0]) * dt)


@dataclass
class HoldResult:
    offset: float             # steps the trajectory starts after t = 0
    frequency: float          # measured first in-plane frequency, units of mu
    crossing_frequency: float  # what counting zero crossings of the tip reads, units of mu
    model_frequency: float    # the model's own at the held spin, units of mu
    held_spin2: float         # thetadot^2 of the hold (model units)
    factored_spin2: float     # thetadot^2 the FD step matrix was last factored at (else nan)


def spin_up_and_hold(mu: float, grid_points: int, time_step: float, spin_up: float,
                     hold: float, offset: float, knot: float = 0.1,
                     method: str = 'fd-staggered') -> HoldResult:
    """Run the scenario of the module docstring once."""
    scene = stiffened_scene()
    unit = spin_unit(scene.beam)
    rate = mu / unit
    plant = Plant(scene, grid_points, time_step, method)
    knots = np.arange(0.0, spin_up + 1e-12, knot)
    angles = rate * (knots / 2 - spin_up / (2 * math.pi) * np.sin(math.pi * knots / spin_up))
    rates = rate * (1.0 - np.cos(math.pi * knots / spin_up)) / 2
    profile = build_profile(list(knots), list(angles), list(rates), start=offset * time_step,
                            hub_angle=0.0)
    up = int(math.ceil((profile.end) / time_step)) + 1
    total = up + int(round(hold / time_step))
    tips = np.empty(total)
    for j in range(total):
        plant.step_angle(profile.angle((j + 1) * time_step))
        tips[j] = plant.tip_deflection
    model = plant.model
    held = plant.hub_rate * scene.beam.time_scale
    own = model.step_frequency(1, held) / scene.beam.time_scale * unit
    window = tips[up:]
    measured = peak_frequency(window, time_step, 0.5 * own / unit, 1.5 * own / unit) * unit
    crossing = zero_crossing_frequency(window, time_step) * unit
    # the spin the FD model's step matrix was last factored at (other methods keep none)
    factors = getattr(plant.state, 'factors', None)
    factored = factors.spin2 if factors is not None else float('nan')
    return HoldResult(offset, measured, crossing, own, held ** 2, factored)
