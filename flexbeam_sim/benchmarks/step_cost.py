"""
Measure the wall time of one model step for every method and grid the accuracy target considers.

Writes config/step_cost.csv (method, grid_points, unknowns, us_per_step),
the cost table planning.accuracy ranks its candidates by, so that a pick is
the same in every run (a resimulation rebuilds the same model).  Each
figure is the best of several rounds of steps of the thesis beam turning
slowly, the methods interleaved so that they see the same machine load:

    python -m flexbeam_sim.benchmarks.step_cost [--out config/step_cost.csv]
        [--methods hermite-exact ...]

--methods measures only those methods and replaces their rows in the
table, keeping the others' (a method added later is measured alone).
Grids above a method's finest (methods.MAX_GRID_POINTS) are left out.
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import config_dir
from flexbeam_sim.planning.accuracy import GRIDS

ROUNDS = 5
STEPS = 400


def step_cost(model, steps: int = STEPS) -> float:
    """Give the wall seconds of one step of `model`, turning slowly."""
    state = model.initial_state()
    start = time.perf_counter()
    for j in range(steps):
        model.step_angle(state, 1e-6 * (j + 1))
    return (time.perf_counter() - start) / steps


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=config_dir() / 'step_cost.csv')
    parser.add_argument('--methods', nargs='+', choices=tuple(methods.METHODS),
                        help='measure only these; the other rows of --out are kept')
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    dt = 1e-3 / scene.beam.time_scale
    chosen = args.methods or tuple(methods.METHODS)
    models = {(m, n): methods.compile_scene(scene, n, dt, m) for m in chosen
              for n in GRIDS if methods.grid_refusal(m, n) is None}
    kept = []
    if args.methods and args.out.exists():
        with open(args.out, newline='') as f:
            kept = list(csv.reader(f))[1:]
        kept = [row for row in kept if row[0] not in chosen]
    best = {key: float('inf') for key in models}
    for round_ in range(ROUNDS):
        for key, model in models.items():
            best[key] = min(best[key], step_cost(model))
        print(f'round {round_ + 1}/{ROUNDS}', flush=True)
    with open(args.out, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['method', 'grid_points', 'unknowns', 'us_per_step'])
        writer.writerows(kept)
        for (m, n), model in models.items():
            writer.writerow([m, n, model.unknowns, f'{best[(m, n)] * 1e6:.2f}'])
    for (m, n), cost in best.items():
        print(f'{m:10s} N = {n:4d}: {cost * 1e6:7.1f} us per step')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
