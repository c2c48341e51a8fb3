"""
A plain model step timed beside its count: python -m flexbeam_sim.benchmarks.step_cost.

    [--methods hermite fd-staggered ...]

config/step_cost.csv, the table planning.accuracy ranks its candidates by,
is counted (planning/step_cost.py, written by `python -m
flexbeam_sim.tools.study`), so it does not depend on the machine's load.
This prints, per method and grid, the best of several interleaved rounds
of plain steps of the thesis beam turning slowly (the methods interleaved
so that they see the same load) beside the count of a plain step converted
by step_cost.MADD_NS: how far the count is from a timing on this machine.
Grids above a method's finest (methods.MAX_GRID_POINTS) are left out.
"""
from __future__ import annotations

import argparse
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model import transition
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import step_cost as counted
from flexbeam_sim.planning.accuracy import GRIDS

ROUNDS = 5
STEPS = 400


def step_cost(model, steps: int = STEPS) -> float:
    """Give the wall seconds of one step of `model`, turning at a held slow rate."""
    state = model.initial_state()
    start = time.perf_counter()
    for j in range(steps):
        model.step_angle(state, 1e-6 * (j + 1))
    return (time.perf_counter() - start) / steps


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--methods', nargs='+', choices=tuple(methods.METHODS),
                        default=tuple(methods.METHODS))
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    dt = 1e-3 / scene.beam.time_scale
    models = {(m, n): methods.compile_scene(scene, n, dt, m) for m in args.methods
              for n in GRIDS if methods.grid_refusal(m, n) is None}
    best = {key: float('inf') for key in models}
    for round_ in range(ROUNDS):
        for key, model in models.items():
            best[key] = min(best[key], step_cost(model))
        print(f'round {round_ + 1}/{ROUNDS}', flush=True)
    print('method          N   timed us   counted us (plain step)   timed / counted')
    for (m, n), cost in best.items():
        plain = counted.plain_step(transition.product_size(models[(m, n)])) * counted.MADD_NS
        print(f'{m:13s} {n:4d} {cost * 1e6:10.1f} {plain * 1e-3:14.1f} {cost * 1e9 / plain:17.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
