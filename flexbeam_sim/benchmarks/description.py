"""
The robot description's figures: what the stretch joints take up, and what the joints cost.

    python -m flexbeam_sim.benchmarks.description [--segments 5 10 20 40]

Runs the thesis maneuver (the rectangular pulse the trajectory node plans:
90 deg in te = 4.980684 s, then 2 s of ringing) on the default model and
prints, per segment count K, the largest distance a chain of fixed-length
pieces would leave its tip from the centre line (description.rigid_chain_shortfall,
what the prismatic stretch joints take up) and the largest stretch joint;
the same at the validity limit (the clamped beam's first mode shape, tip
at 10 % of L);
then the wall time of one joint_states message with the beam joints against
the hub's alone, and of one URDF from xacro.  docs/ros_usage.md holds the
figures.
"""
from __future__ import annotations

import argparse
import math
import time

from flexbeam_sim.model.modal import cantilever_roots
from flexbeam_sim.model.modal import mode_shape
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes import messages
from flexbeam_sim.sim import description
import numpy as np

TE = 4.980684        # s, the thesis pulse the trajectory node plans (docs/ros_usage.md)


def _best(call, repeat=5, number=2000) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            call()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--segments', type=int, nargs='+', default=[5, 10, 20, 40])
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    plant = Plant(scene, grid_points=20, time_step=1e-3)
    length = scene.beam.length
    rate = (math.pi / 2) / TE
    worst = {k: [0.0, 0.0] for k in args.segments}
    peak_tip = 0.0
    for step in range(int(round((TE + 2.0) / plant.time_step))):
        plant.step_velocity(rate if step * plant.time_step < TE else 0.0)
        if step % 10:
            continue
        x, v = plant.beam_shape()
        peak_tip = max(peak_tip, abs(v[-1]))
        for k in args.segments:
            positions, _ = description.beam_joints(k, length, x, v, np.zeros_like(x))
            worst[k][0] = max(worst[k][0], description.rigid_chain_shortfall(k, length, x, v))
            worst[k][1] = max(worst[k][1], positions[1::2].max())
    x = np.linspace(0.0, length, 201)
    shape = mode_shape(cantilever_roots(1), x / length)[0]    # the clamped beam's first
    limit = 0.1 * length * shape / shape[-1]
    print(f'thesis maneuver (N = 20, dt = 1 ms), peak tip deflection {peak_tip * 1e3:.2f} mm')
    print(' K   fixed-length chain: tip off by (maneuver / at the 10% limit)   largest stretch')
    for k in args.segments:
        at_limit = description.rigid_chain_shortfall(k, length, x, limit)
        print(f'{k:3d}   {worst[k][0] * 1e6:10.2f} um / {at_limit * 1e3:8.3f} mm'
              f'{worst[k][1] * 1e6:22.3f} um')
    k = description.DEFAULT_SEGMENTS
    hub_only = _best(lambda: messages.joint_state(1, 0.1, 0.2, 0.3))
    with_beam = _best(lambda: messages.joint_state(1, 0.1, 0.2, 0.3,
                                                   description.arm_joints(plant, k)))
    urdf = _best(lambda: description.robot_description(scene, k), repeat=3, number=5)
    print(f'joint_states message: hub only {hub_only * 1e6:.2f} us, with K = {k} beam joints '
          f'{with_beam * 1e6:.2f} us (best of 5 x 2000); URDF from xacro, K = {k}: '
          f'{urdf * 1e3:.1f} ms (best of 3 x 5)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
