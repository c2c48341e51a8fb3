"""Cost of a model step for each shipped scene.

    python -m flexbeam_sim.benchmarks.scenes [--grid-points N] [--steps S] [--figure PNG]

Steps the plant (no ROS) through the thesis pulse, velocity- or
torque-driven as the scene says, and prints microseconds per step and the
ratio to the thesis scene measured in the same run.  --figure also draws
each scene's tip deflection under the thesis pulse (hub velocity
prescribed in every scene, so the effects are compared on one motion).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import config_dir

SCENES = config_dir() / 'scenes'
ORDER = ('rigid', 'thesis', 'rayleigh', 'coupled', 'fast_spin', 'damped', 'payload')


def step_cost(scene, grid_points: int, steps: int) -> float:
    plant = Plant(scene, grid_points, 1e-3)
    start = time.perf_counter()
    for j in range(steps):
        if scene.drive == 'torque':
            plant.step_torque(0.01 if j < steps // 4 else 0.0)
        else:
            plant.step_velocity(0.315 if j < steps // 2 else 0.0)
    return (time.perf_counter() - start) / steps


def thesis_pulse_figure(path, grid_points: int) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    rate, te, end, dt = 0.31538, 4.9807, 8.0, 1e-3
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name in ORDER:
        scene = load_scene(SCENES / f'{name}.yaml')
        plant = Plant(scene, grid_points, dt)
        tip = []
        for j in range(int(end / dt)):
            plant.step_velocity(rate if j * dt < te else 0.0)
            tip.append(plant.tip_deflection)
        # every scene is driven by the same hub velocity here, whatever its own drive
        ax.plot(np.arange(1, len(tip) + 1) * dt, np.array(tip) * 1e3, lw=0.9,
                label=scene.describe().split(',')[0])
    limit = 0.1 * scene.beam.length * 1e3
    for sign in (1, -1):
        ax.axhline(sign * limit, color='r', ls='--', lw=0.7)
    ax.text(0.05, limit * 1.02, "10 % of L: the model's validity", color='r', fontsize=7)
    ax.axvline(te, color='grey', ls=':', lw=1)
    ax.set(xlabel='time (s)', ylabel='tip deflection (mm)',
           title=f'The thesis pulse (90 deg in {te} s) in every shipped scene, N = {grid_points}, dt = 1 ms')
    ax.legend(fontsize=7, loc='lower left')
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f'wrote {path}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--grid-points', type=int, default=20)
    parser.add_argument('--steps', type=int, default=5000)
    parser.add_argument('--figure', default=None, help="also draw the scenes' tip deflection to this PNG")
    args = parser.parse_args(argv)
    if args.figure:
        thesis_pulse_figure(args.figure, args.grid_points)
    scenes = {name: load_scene(SCENES / f'{name}.yaml') for name in ORDER}
    best = {name: float('inf') for name in ORDER}
    for _ in range(5):         # round robin, so a slow spell of the machine hits every scene
        for name, scene in scenes.items():
            best[name] = min(best[name], step_cost(scene, args.grid_points, args.steps))
    costs = {name: (scenes[name], best[name]) for name in ORDER}
    base = costs['thesis'][1]
    print(f'N = {args.grid_points}, dt = 1 ms, best of 5 round-robin runs of {args.steps} steps')
    print('| scene | effects | unknowns | us per step | vs thesis |')
    print('|---|---|---|---|---|')
    for name, (scene, cost) in costs.items():
        unknowns = Plant(scene, args.grid_points, 1e-3).model.unknowns
        print(f"| {name} | {scene.describe().split(': ', 1)[1]} | {unknowns} | {cost * 1e6:.1f} | {cost / base:.2f} |")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
