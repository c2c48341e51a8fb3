"""
Print the in-plane frequency after a smooth spin-up, against the published one.

The maneuver and the frequency reading are flexbeam_sim.sim.spin_hold's (its
docstring says how); this script prints, for each offset of the trajectory
against the model's steps, that frequency against the reference
sqrt(flap^2 - mu^2) (published flapwise 51.0805 at mu = 50), against the
model's own frequency at the held spin, and the spin the step matrix was
last factored at:

    python -m flexbeam_sim.benchmarks.spin_hold [--mu 50] [--grid-points 40]
"""
from __future__ import annotations

import argparse
import math
import time

from flexbeam_sim.sim.spin_hold import spin_up_and_hold

# Published first flapwise frequency of a cantilever spinning about its root
# at mu = 50 (units sqrt(EI / (rho A L^4))), as issue 10 quotes it.
FLAPWISE_AT_50 = 51.0805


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
        start = time.perf_counter()
        r = spin_up_and_hold(args.mu, args.grid_points, args.time_step, args.spin_up, args.hold,
                             offset, args.knot, args.method)
        wall = time.perf_counter() - start
        print(f'| {offset:g} | {r.frequency:.5f} | {r.frequency / ref - 1:+.3%} | '
              f'{r.frequency / r.model_frequency - 1:+.2e} | {r.crossing_frequency:.3f} | '
              f'{r.factored_spin2 / r.held_spin2 - 1:+.2e} | {wall:.1f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
