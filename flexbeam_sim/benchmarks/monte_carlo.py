"""
The sensitivity study's Monte Carlo: its runs one at a time against one batch of arms.

The same drawn beams (tools/sensitivity.draws) and the same five plans,
three ways in one run:

- before: each run the study's former FD run (methods.simulate,
  fd-staggered, the command's rate steps inside a step split there), one
  at a time in this process;
- alone: each run a plant.Plant of the simulator's model stepped on its own
  with the angle prescribed at every step (sensitivity.run_alone);
- batch: the same runs as one batch of arms, a group per beam
  (sensitivity.run_task), best of ROUNDS;

and the largest difference of the batch's residuals from the ones alone:

    python -m flexbeam_sim.benchmarks.monte_carlo [--samples 5]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import planner
from flexbeam_sim.tools import sensitivity
import numpy as np

ROUNDS = 3
BEFORE_METHOD = 'fd-staggered'


def run_before(plan, draw, nominal) -> float:
    """Give the first-mode residual (m) of one run as the study ran it before the batch."""
    beam = dataclasses.replace(nominal, youngs_modulus=nominal.youngs_modulus * draw.stiffness,
                               hub_inertia=nominal.hub_inertia * draw.hub_inertia)
    ts = beam.time_scale
    effects = Effects(payload_mass=draw.payload_mass / (beam.density * beam.area * beam.length))
    times, rates = plan.profile.times, plan.profile.rates
    profile = VelocitySteps(tuple(t / ts for t in times), tuple(r * ts for r in rates))
    step = sensitivity.TIME_STEP / ts
    end = (math.ceil(times[-1] / sensitivity.TIME_STEP) + 10) * step
    solution = methods.simulate(beam.nondimensional(), profile, end, BEFORE_METHOD,
                                grid_points=sensitivity.GRID_POINTS, time_step=step,
                                residual_modes=1, effects=effects)
    _, shapes = methods.fd_modes(solution.model, 1)
    tip = abs(float(solution.model.grid.tip @ shapes[:solution.model.n_bending, 0]))
    return float(solution.residual[0]) * tip * beam.length


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=5, help='drawn beams (each every shape)')
    args = parser.parse_args(argv)
    tasks, plans, _ = sensitivity.monte_carlo_tasks(args.samples, chunk=args.samples)
    task = tasks[0]
    runs = args.samples * len(plans)
    print(f'{args.samples} beams x {len(plans)} shapes = {runs} runs of '
          f'{len(task.rates[0])} steps, N = {sensitivity.GRID_POINTS}; {os.cpu_count()} cores, '
          f'load average {os.getloadavg()[0]:.1f}, '
          f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS", "unset")}')
    fd_model = planner.PlanningModel(load_beam(default_beam_file()), sensitivity.GRID_POINTS,
                                     BEFORE_METHOD, sensitivity.TIME_STEP)
    fd_plans = [planner.plan_maneuver(fd_model, sensitivity.ANGLE, k=sensitivity.K_INDEX,
                                      shape=shape) for shape in plans]
    clocks = {}

    def timed(name, work):
        start, cpu = time.perf_counter(), time.process_time()
        result = work()
        wall, used = time.perf_counter() - start, time.process_time() - cpu
        best = clocks.get(name, (math.inf, math.inf))
        clocks[name] = (min(best[0], wall), min(best[1], used))
        return result

    batch = timed('batch', lambda: sensitivity.run_task(task)[0])
    timed('before', lambda: [run_before(p, d, task.beam) for d in task.draws for p in fd_plans])
    alone = timed('alone', lambda: sensitivity.run_alone(task))
    for _ in range(ROUNDS - 1):
        timed('batch', lambda: sensitivity.run_task(task)[0])
    for name in ('before', 'alone', 'batch'):
        wall, used = clocks[name]
        print(f'{name:6s}: {wall:7.2f} s wall, {used:7.2f} s CPU '
              f'({used / runs * 1e3:7.2f} ms CPU a run); CPU ratio to the batch '
              f'{used / clocks["batch"][1]:6.1f}')
    batch, alone = np.array(batch), np.array(alone)
    same_fault = np.array_equal(np.isnan(batch[:, 0]), np.isnan(alone[:, 0]))
    ok = ~np.isnan(alone[:, 0])
    scale = np.max(np.abs(alone[ok, 0]))
    equal = np.array_equal(batch[:, 1], alone[:, 1])
    print(f'batch against alone: largest residual difference '
          f'{np.max(np.abs(batch[ok, 0] - alone[ok, 0])) / scale:.2e} of the largest residual '
          f'({scale * 1e3:.3f} mm), frequencies equal: {equal}, '
          f'the same {int((~ok).sum())} run(s) past the limit: {same_fault}')
    print(f'load average at the end {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
