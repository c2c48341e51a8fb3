"""
What the trajectory node's plan printout costs: python -m flexbeam_sim.benchmarks.plan_printout.

Before it sends anything the `trajectory` node prints its plan and, with
compare_shapes, a table of how every pulse shape of the same length copes
with frequency errors (planning/sensitivity.py: compare_shapes).  This
times the plan for the thesis maneuver (pi/2 rad, mode 1, k = 6) on the
simulator's default grid and its default printout (Plan.describe), then
the table, shape by shape, best of `--repeats`.

Run it with PYTHONPATH at another checkout to time that one in the same
conditions (the script uses only compare_shapes and plan_maneuver).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
import time

from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import planner
from flexbeam_sim.planning import sensitivity


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    effects = scene.undamped().compiled_effects()
    model = planner.PlanningModel(scene.beam, 20, 'hermite', 1e-3, effects)
    start = time.perf_counter()
    plan = planner.plan_maneuver(model, math.pi / 2, mode=1, k=6)
    planned = time.perf_counter() - start
    start = time.perf_counter()
    plan.describe()
    described = time.perf_counter() - start
    print(f'flexbeam_sim from {Path(planner.__file__).resolve().parents[1]}; '
          f'te = {plan.final_time:.4f} s on {model.describe()}')
    print(f'  the plan (first call, compiles the grid) {planned:7.3f} s, '
          f'its default printout {described:7.4f} s')
    for shape in planner.SHAPES:
        best = math.inf
        for _ in range(args.repeats):
            start = time.perf_counter()
            planner.plan_maneuver(model, math.pi / 2, final_time=plan.final_time, mode=1,
                                  shape=shape)
            best = min(best, time.perf_counter() - start)
        print(f'  plan_maneuver {shape:<12} {best:7.3f} s', flush=True)
    best = math.inf
    for i in range(args.repeats):
        start = time.perf_counter()
        sensitivity.compare_shapes(model, math.pi / 2, final_time=plan.final_time, mode=1)
        best = min(best, time.perf_counter() - start)
        print(f'  compare_shapes, run {i + 1}: {time.perf_counter() - start:.3f} s', flush=True)
    print(f'compare_shapes (the printed table), best of {args.repeats}: {best:.3f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
