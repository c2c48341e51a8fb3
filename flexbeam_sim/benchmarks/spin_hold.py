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

It prints, for each offset, that frequency against the reference
sqrt(flap^2 - mu^2) (published flapwise 51.0805 at mu = 50), against the
model's own frequency at the held spin, and the spin the step matrix was
last factored at:

    python -m flexbeam_sim.benchmarks.spin_hold [--mu 50] [--grid-points 40]
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from dataclasses import replace
import math
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.trajectory import build_profile
import numpy as np
from scipy.optimize import minimize_scalar

# Published first flapwise frequency of a cantilever spinning about its root
# at mu = 50 (units sqrt(EI / (rho A L^4))), as issue 10 quotes it.
FLAPWISE_AT_50 = 51.0805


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
    wall: float               # s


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
    start = time.perf_counter()
    for j in range(total):
        plant.step_angle(profile.angle((j + 1) * time_step))
        tips[j] = plant.tip_deflection
    wall = time.perf_counter() - start
    model = plant.model
    held = plant.hub_rate * scene.beam.time_scale
    own = model.step_frequency(1, held) / scene.beam.time_scale * unit
    window = tips[up:]
    measured = peak_frequency(window, time_step, 0.5 * own / unit, 1.5 * own / unit) * unit
    crossing = zero_crossing_frequency(window, time_step) * unit
    # the spin the FD model's step matrix was last factored at (other methods keep none)
    factors = getattr(plant.state, 'factors', None)
    factored = factors.spin2 if factors is not None else float('nan')
    return HoldResult(offset, measured, crossing, own, held ** 2, factored, wall)


def reference_frequency(mu: float) -> float:
    """Give the first in-plane frequency sqrt(flap^2 - mu^2) at mu = 50, units of mu."""
    if mu != 50.0:
        raise ValueError('the published flapwise value is the one at mu = 50')
    return math.sqrt(FLAPWISE_AT_50 ** 2 - mu ** 2)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--mu', type=float, default=50.0)
    parser.add_argument('--grid-points', type=int, default=40)
    parser.add_argument('--time-step', type=float, default=1e-3)
    parser.add_argument('--method', default='fd-staggered')
    parser.add_argument('--spin-up', type=float, default=60.0, help='s')
    parser.add_argument('--hold', type=float, default=8.0, help='s')
    parser.add_argument('--knot', type=float, default=0.1, help='s between trajectory points')
    parser.add_argument('--offsets', type=float, nargs='+', default=[0.0, 0.25, 0.5, 0.77])
    args = parser.parse_args(argv)
    ref = reference_frequency(args.mu) if args.mu == 50.0 else float('nan')
    print(f'mu = {args.mu:g}, N = {args.grid_points}, dt = {args.time_step * 1e3:g} ms, '
          f'method {args.method}, spin-up {args.spin_up:g} s, knots every {args.knot:g} s; '
          f'reference {ref:.5f}')
    print('| offset (steps) | frequency | vs reference | vs model at held spin | '
          'zero crossings read | factored at / held spin^2 - 1 | wall s |')
    print('|---|---|---|---|---|---|---|')
    for offset in args.offsets:
        r = spin_up_and_hold(args.mu, args.grid_points, args.time_step, args.spin_up, args.hold,
                             offset, args.knot, args.method)
        print(f'| {offset:g} | {r.frequency:.5f} | {r.frequency / ref - 1:+.3%} | '
              f'{r.frequency / r.model_frequency - 1:+.2e} | {r.crossing_frequency:.3f} | '
              f'{r.factored_spin2 / r.held_spin2 - 1:+.2e} | {r.wall:.1f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
