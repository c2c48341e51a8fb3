"""
Wall time of methods.simulate per step: python -m flexbeam_sim.benchmarks.simulate_cost.

A held-rate pulse (0.3 rad/s) at the node's 1 ms step, with the default
method (hermite), at grids on both sides of the product rule's size limit
(model/transition.py).  Uses only methods.simulate, so it runs on older
checkouts too (PYTHONPATH=<checkout> python <this file>); docs/realtime.md
quotes the figures.
"""
from __future__ import annotations

import argparse
import math
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.scene import load_scene


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--method', default='hermite')
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    beam, scale = scene.beam.nondimensional(), scene.beam.time_scale
    h = 1e-3 / scale
    for n, steps in ((20, 4000), (40, 4000), (200, 1500)):
        pulse = rectangular_pulse(0.3 * scale, steps * h / 2)
        best = math.inf
        for _ in range(3):
            start = time.perf_counter()
            methods.simulate(beam, pulse, steps * h, args.method, grid_points=n, time_step=h)
            best = min(best, time.perf_counter() - start)
        print(f'N = {n:3d}: {steps} steps, best of 3 {best:.3f} s, '
              f'{best / steps * 1e6:.1f} us a step')


if __name__ == '__main__':
    main()
