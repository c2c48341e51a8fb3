"""
Compile cost of the model against grid size: python -m flexbeam_sim.benchmarks.compile_cost.

For each shipped scene and N, compiles the plant (what a run-time change of
grid_points does) and prints the wall time (best of three) and the peak of
Python's traced memory.  O(N) assembly shows as time and memory growing
in proportion to N.
"""
from __future__ import annotations

import argparse
import sys
import time
import tracemalloc

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene

SCENES = ('thesis', 'rayleigh', 'coupled', 'fast_spin', 'damped', 'payload')


def measure(scene, grid_points: int) -> tuple[float, float]:
    best = float('inf')
    for _ in range(3):
        start = time.perf_counter()
        Plant(scene, grid_points, 1e-3, 'fd')
        best = min(best, time.perf_counter() - start)
    tracemalloc.start()
    try:
        Plant(scene, grid_points, 1e-3, 'fd')
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return best, peak / 1e6


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    p.add_argument('--grid-points', type=int, nargs='+', default=[250, 500, 1000, 2000])
    a = p.parse_args(argv)
    print('| scene | ' + ' | '.join(f'N = {n}: s, MB' for n in a.grid_points) + ' |')
    print('|---' * (len(a.grid_points) + 1) + '|')
    for name in SCENES:
        scene = load_scene(f'scenes/{name}.yaml')
        cells = [measure(scene, n) for n in a.grid_points]
        print(f'| {name} | ' + ' | '.join(f'{t:.4f}, {mb:.2f}' for t, mb in cells) + ' |',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
