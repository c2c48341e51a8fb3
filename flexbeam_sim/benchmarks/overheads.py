"""
Per-call costs that code comments argue from: python -m flexbeam_sim.benchmarks.overheads.

Prints, measured in one run on this machine: one model step (N = 20 and
200, fd and the default method hermite), one evaluation of a trajectory's angle profile (pure
Python) against numpy.interp on the same knots, and building the beam
marker message for a fine grid with and without thinning its vertices.
docs/architecture.md quotes the figures.
"""
from __future__ import annotations

import argparse
import timeit

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes import messages
from flexbeam_sim.sim.trajectory import build_profile
import numpy as np


def per_call(fn, repeat: int) -> float:
    """Return the best of five timings of `repeat` calls, in microseconds per call."""
    return min(timeit.repeat(fn, number=repeat, repeat=5)) / repeat * 1e6


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--repeat', type=int, default=2000, help='calls per timing')
    n = parser.parse_args(argv).repeat
    scene = load_scene(DEFAULT_SCENE)

    plant = Plant(scene, 20, 1e-3, 'fd-staggered')
    step = per_call(lambda: plant.step_velocity(0.1), n)
    times = [0.1 * i for i in range(11)]
    profile = build_profile(times, velocities=[0.3] * 11, start=0.0, hub_angle=0.0)
    knots_t, knots_a = np.array(times), np.array([0.03 * i for i in range(11)])
    python = per_call(lambda: profile.angle(0.537), n)
    interp = per_call(lambda: float(np.interp(0.537, knots_t, knots_a)), n)
    hermite = Plant(scene, 20, 1e-3, 'hermite')
    hermite_step = per_call(lambda: hermite.step_velocity(0.1), n)
    print(f'model step, N = 20, fd:                  {step:8.2f} us')
    print(f'model step, N = 20, hermite:             {hermite_step:8.2f} us')
    print(f'trajectory angle, pure Python:          {python:8.2f} us '
          f'({python / step:.1%} of a step)')
    print(f'the same with numpy.interp:             {interp:8.2f} us '
          f'({interp / step:.1%} of a step)')

    fine = Plant(scene, 200, 1e-3, 'fd-staggered')
    fine.step_velocity(0.1)
    x, v = fine.beam_shape()
    stamp = 0
    thinned = per_call(lambda: messages.beam_marker(stamp, 'world', 0.1, 0.05, x, v), n // 10)
    limit, messages.MARKER_MAX_POINTS = messages.MARKER_MAX_POINTS, len(x) + 1
    try:
        full = per_call(lambda: messages.beam_marker(stamp, 'world', 0.1, 0.05, x, v), n // 10)
    finally:
        messages.MARKER_MAX_POINTS = limit
    fine_step = per_call(lambda: fine.step_velocity(0.1), n // 10)
    fine_hermite = Plant(scene, 200, 1e-3, 'hermite')
    fine_hermite_step = per_call(lambda: fine_hermite.step_velocity(0.1), n // 10)
    print(f'model step, N = 200, fd:                 {fine_step:8.2f} us')
    print(f'model step, N = 200, hermite:            {fine_hermite_step:8.2f} us')
    print(f'beam marker, {len(x)} vertices:             {full:8.2f} us')
    print(f'beam marker, thinned to {limit} vertices:    {thinned:8.2f} us')


if __name__ == '__main__':
    main()
