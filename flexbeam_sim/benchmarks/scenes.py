"""
Cost of a model step for each shipped scene.

    python -m flexbeam_sim.benchmarks.scenes [--grid-points N] [--steps S] [--figure PNG]

Steps the plant (no ROS) through the thesis pulse, velocity- or
torque-driven as the scene says, and prints microseconds per step and the
ratio to the thesis scene measured in the same run.  A scene with sensors
pays for its measurement chain in every step, as the engine runs it.
--figure also draws each scene's tip deflection under the thesis pulse
(the same hub velocity command in every scene, so the effects are compared
on one motion; lab_motor follows it through its velocity loop and torque
limit, noisy_sensors is drawn as its sensors report it), and below it the
hub rate and torque of the ideal arm beside the lab motor's.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import config_dir
from flexbeam_sim.sim.sensors import Sensors

SCENES = config_dir() / 'scenes'
ORDER = ('rigid', 'thesis', 'rayleigh', 'coupled', 'fast_spin', 'damped', 'payload',
         'lab_motor', 'noisy_sensors')


def step_cost(scene, grid_points: int, steps: int) -> float:
    plant = Plant(scene, grid_points, 1e-3)
    sensors = _sensors(scene, plant)
    start = time.perf_counter()
    for j in range(steps):
        if scene.drive == 'torque':
            plant.step_torque(0.01 if j < steps // 4 else 0.0)
        else:
            plant.step_velocity(0.315 if j < steps // 2 else 0.0)
        if sensors is not None:
            sensors.observe(plant, j + 1, (j + 1) * 1e-3)
    return (time.perf_counter() - start) / steps


def _sensors(scene, plant):
    if scene.sensors is None:
        return None
    sensors = Sensors(scene.sensors, plant.time_step, scene.seed, scene.source)
    sensors.restart(plant, 0, 0.0)
    return sensors


def thesis_pulse_figure(path, grid_points: int) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    rate, te, end, dt = 0.31538, 4.9807, 8.0, 1e-3
    fig, (ax, ax_rate, ax_torque) = plt.subplots(
        3, 1, figsize=(9, 10), sharex=True, gridspec_kw={'height_ratios': [2, 1, 1]})
    hub = {}
    for name in ORDER:
        scene = load_scene(SCENES / f'{name}.yaml')
        plant = Plant(scene, grid_points, dt)
        sensors = _sensors(scene, plant)
        tip, rates, torques = [], [], []
        for j in range(int(end / dt)):
            plant.step_velocity(rate if j * dt < te else 0.0)
            if sensors is None:
                tip.append(plant.tip_deflection)
            else:
                sensors.observe(plant, j + 1, (j + 1) * dt)
                tip.append(sensors.measure(j + 1).tip_deflection)
            rates.append(plant.hub_rate)
            torques.append(plant.hub_torque)
        t = np.arange(1, len(tip) + 1) * dt
        # every scene gets the same hub velocity command, whatever its own drive
        label = scene.describe().split(',')[0]
        if name == 'noisy_sensors':
            label = 'noisy_sensors: flexure, as its sensors report it'
        ax.plot(t, np.array(tip) * 1e3, lw=0.9, label=label)
        hub[name] = (t, np.array(rates), np.array(torques))
    limit = 0.1 * scene.beam.length * 1e3
    for sign in (1, -1):
        ax.axhline(sign * limit, color='r', ls='--', lw=0.7)
    ax.text(0.05, limit * 1.02, "10 % of L: the model's validity", color='r', fontsize=7)
    ax.set(ylabel='tip deflection (mm)',
           title=f'The thesis pulse (90 deg in {te} s) in every shipped scene, '
                 f'N = {grid_points}, dt = 1 ms')
    ax.legend(fontsize=7, loc='lower left')
    motor = load_scene(SCENES / 'lab_motor.yaml').actuator
    for name, style in (('thesis', '-'), ('lab_motor', '-')):
        t, rates, torques = hub[name]
        label = ('ideal rate (thesis)' if name == 'thesis'
                 else 'lab_motor (PI loop, limit, friction)')
        ax_rate.plot(t, rates, style, lw=0.9, label=label)
        ax_torque.plot(t, torques, style, lw=0.9, label=label)
    for sign in (1, -1):
        ax_torque.axhline(sign * motor.torque_limit, color='k', ls=':', lw=0.7)
    ax_rate.set(ylabel='hub rate (rad/s)')
    ax_rate.legend(fontsize=7, loc='upper right')
    ax_torque.set(xlabel='time (s)', ylabel='hub torque (N m)',
                  ylim=(-2.5 * motor.torque_limit, 2.5 * motor.torque_limit))
    ax_torque.text(0.05, motor.torque_limit * 1.05, 'lab_motor torque limit', fontsize=7)
    ax_torque.legend(fontsize=7, loc='lower right')
    for axis in (ax, ax_rate, ax_torque):
        axis.axvline(te, color='grey', ls=':', lw=1)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f'wrote {path}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--grid-points', type=int, default=20)
    parser.add_argument('--steps', type=int, default=5000)
    parser.add_argument('--figure', default=None,
                        help="also draw the scenes' tip deflection to this PNG")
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
        effects = scene.describe().split(': ', 1)[1]
        print(f'| {name} | {effects} | {unknowns} | {cost * 1e6:.1f} | {cost / base:.2f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
