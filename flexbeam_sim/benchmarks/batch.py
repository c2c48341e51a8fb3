"""
Arm-steps per second of a batch of arms (model/batch.py) beside one arm stepped alone.

The thesis scene at N grid points, M arms each with its own command (a
slow random walk of hub rates, or of torques), against plant.Plant
stepping one arm at a time in the same run, best of ROUNDS, the two
interleaved so that they see the same machine load.  Each rate is given
by the wall clock and by the process's CPU time (on a shared machine the
CPU time is the steadier of the two):

    python -m flexbeam_sim.benchmarks.batch [--grid-points 20] [--arms 1000]
"""
from __future__ import annotations

import argparse
import os
import time

from flexbeam_sim.model.batch import ArmBatch
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np

ROUNDS = 5
BATCH_STEPS = 50
SINGLE_STEPS = 1000
SCALE = {'velocity': 0.15, 'torque': 0.005}


def walk(steps: int, arms: int, scale: float) -> np.ndarray:
    rng = np.random.default_rng(0)
    return scale * np.cumsum(rng.normal(size=(steps, arms)), axis=0) / np.sqrt(steps)


def batch_rate(batch: ArmBatch, drive: str) -> np.ndarray:
    """Give arm-steps per second (wall, CPU) of BATCH_STEPS steps of the whole batch."""
    batch.reset()
    rows = walk(BATCH_STEPS, batch.arms, SCALE[drive])
    step = getattr(batch, f'step_{drive}')
    start, cpu = time.perf_counter(), time.process_time()
    for row in rows:
        step(row)
    return BATCH_STEPS * batch.arms / np.array([time.perf_counter() - start,
                                                time.process_time() - cpu])


def single_rate(plant: Plant, drive: str) -> np.ndarray:
    """Give steps per second (wall, CPU) of one arm stepped alone."""
    plant.reset()
    rows = [float(v) for v in walk(SINGLE_STEPS, 1, SCALE[drive])[:, 0]]
    step = getattr(plant, f'step_{drive}')
    start, cpu = time.perf_counter(), time.process_time()
    for value in rows:
        step(value)
    return SINGLE_STEPS / np.array([time.perf_counter() - start, time.process_time() - cpu])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--grid-points', type=int, default=20)
    parser.add_argument('--arms', type=int, default=1000)
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    plant = Plant(scene, args.grid_points, 1e-3)
    batch = ArmBatch(Plant(scene, args.grid_points, 1e-3), args.arms)
    print(f'thesis scene, N = {args.grid_points}, M = {args.arms} arms, '
          f'{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, '
          f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS", "unset")}')
    for drive in ('velocity', 'torque'):
        best_batch, best_single = np.zeros(2), np.zeros(2)
        for _ in range(ROUNDS):
            best_batch = np.maximum(best_batch, batch_rate(batch, drive))
            best_single = np.maximum(best_single, single_rate(plant, drive))
        for clock, b, s in zip(('wall', 'CPU'), best_batch, best_single):
            print(f'{drive:8s} drive, {clock:4s}: batch {b:10.3g} arm-steps/s, '
                  f'one arm alone {s:10.3g} steps/s ({1e6 / s:6.1f} us a step), '
                  f'ratio {b / s:6.1f}')
    print(f'load average at the end {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
