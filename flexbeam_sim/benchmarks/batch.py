"""
Arm-steps per second of a batch of arms (model/batch.py) beside one arm stepped alone.

The thesis scene at N grid points, M arms each with its own command (a
slow random walk of hub rates, or of torques), against plant.Plant
stepping one arm at a time in the same run, best of ROUNDS, all of them
interleaved so that they see the same machine load.  The batch is timed
at each thread count asked for (`ArmBatch(..., threads=T)`), and with
`--before FILE` also the ArmBatch of another version's model/batch.py
(e.g. `git show BASE:flexbeam_sim/model/batch.py > /tmp/before.py`),
stepped in the caller's thread as that version does, and its ratio is the
median over the rounds of each round's ratio (the load moves between
rounds more than between the parts of one).  Each rate is given
by the wall clock and by the process's CPU time (all its threads; on a
shared machine the CPU time is the steadier of the two):

    python -m flexbeam_sim.benchmarks.batch [--grid-points 20] [--arms 1000]
        [--threads 1 2] [--before FILE] [--rounds 5]
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import time

from flexbeam_sim.model import blas_threads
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


def batch_rate(batch, drive: str) -> np.ndarray:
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


def before_class(path: str):
    """Give the ArmBatch class of another version's model/batch.py."""
    spec = importlib.util.spec_from_file_location('flexbeam_sim_batch_before', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ArmBatch


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--grid-points', type=int, default=20)
    parser.add_argument('--arms', type=int, default=1000)
    parser.add_argument('--threads', type=int, nargs='+', default=[1, 2])
    parser.add_argument('--before', metavar='FILE',
                        help="another version's model/batch.py, timed beside")
    parser.add_argument('--rounds', type=int, default=ROUNDS)
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    plant = Plant(scene, args.grid_points, 1e-3)
    batches = {f'threads {t}': ArmBatch(Plant(scene, args.grid_points, 1e-3), args.arms,
                                        threads=t) for t in args.threads}
    if args.before:
        batches['before'] = before_class(args.before)(Plant(scene, args.grid_points, 1e-3),
                                                      args.arms)
    print(f'thesis scene, N = {args.grid_points}, M = {args.arms} arms, '
          f'{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, '
          f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS", "unset")} '
          f'(OpenBLAS threads {blas_threads.threads()}; held at 1 in threaded steps)')
    for drive in ('velocity', 'torque'):
        rates = {name: [] for name in batches}        # (wall, CPU) a round
        best_single = np.zeros(2)
        for _ in range(args.rounds):
            for name, batch in batches.items():
                rates[name].append(batch_rate(batch, drive))
            best_single = np.maximum(best_single, single_rate(plant, drive))
        rates = {name: np.array(values) for name, values in rates.items()}
        for k, clock in enumerate(('wall', 'CPU')):
            s = best_single[k]
            print(f'{drive} drive, {clock}: one arm alone {s:10.3g} steps/s '
                  f'({1e6 / s:6.1f} us a step)')
            for name, values in rates.items():
                best = np.max(values[:, k])
                versus = ''
                if 'before' in rates and name != 'before':
                    ratio = np.median(values[:, k] / rates['before'][:, k])
                    versus = f', {ratio:5.2f} x before'
                print(f'  batch, {name:9s}: {best:10.3g} arm-steps/s, '
                      f'ratio to one arm {best / s:6.1f}{versus}')
    print(f'load average at the end {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
