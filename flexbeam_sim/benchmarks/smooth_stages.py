"""
Order in time of prescribed smooth hub motion, taken at the Gauss stage times (issue 25).

Prints, per maneuver and method, the largest tip difference from the same
grid (N = 20, thesis beam) run at a tiny step, relative to the peak, at the
multiples of 4 ms, and the order between successive halvings:

- `C4 turn`: 0.5 rad in 0.6517 s by a degree-9 polynomial whose rate's
  first three derivatives vanish at both ends, sent through the engine as
  a trajectory (the node's path);
- `quintic`: a two-point quintic JointTrajectory-style spline through the
  engine (rest, 0.25 rad at 0.3013 s moving at 0.9 rad/s, 0.5 rad at rest at
  0.6517 s): the acceleration is continuous, its derivative jumps at the knots;
- `smoothed pulse`: docs/peers' half-cosine rate ramps (90 degrees in 1 s,
  ramps of 0.05 s) through `methods.simulate`: the acceleration jumps at the
  ramps' ends.

    python -m flexbeam_sim.benchmarks.smooth_stages [--quick]
"""
from __future__ import annotations

import argparse
import math
from types import SimpleNamespace as Msg

from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.methods import simulate
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.trajectory import AngleProfile
import numpy as np

SAMPLE = 0.004      # s
SCENE = 'scenes/thesis.yaml'


def _c4_turn():
    c, duration = (0, 0, 0, 0, 0, 126, -420, 540, -315, 70), 0.6517
    return AngleProfile(0.0, (0.0, duration),
                        (tuple(0.5 * a / duration ** k for k, a in enumerate(c)),), 0.0, 'quintic')


def _quintic_message():
    points = ((0.3013, 0.25, 0.9), (0.6517, 0.5, 0.0))
    return Msg(joint_names=['hub'], points=[Msg(
        time_from_start=Msg(sec=int(t), nanosec=int(round((t % 1) * 1e9))), positions=[p],
        velocities=[v], accelerations=[0.0], effort=[]) for t, p, v in points])


def _engine_tips(dt, method, start, end=0.7):
    engine = Engine(Plant(load_scene(SCENE), 20, dt, method), Limits(10.0, 10.0))
    start(engine)
    every, tips = round(SAMPLE / dt), []
    for j in range(round(end / dt)):
        engine.step()
        if (j + 1) % every == 0:
            tips.append(engine.plant.tip_deflection)
    return np.array(tips)


def _pulse_tips(dt, method):
    beam = load_beam(default_beam_file())
    nd, scale = beam.nondimensional(), beam.time_scale
    pulse = SmoothedPulse(math.pi / 2, 1.0 / scale, 0.05 / scale)
    run = simulate(nd, pulse, 1.5 / scale, method, grid_points=20, time_step=dt / scale)
    return run.tip_deflection[::round(SAMPLE / dt)]


MANEUVERS = {
    'C4 turn': lambda dt, m: _engine_tips(dt, m, lambda e: e.drive.command_trajectory(_c4_turn())),
    'quintic': lambda dt, m: _engine_tips(
        dt, m, lambda e: e.command(TRAJECTORY, _quintic_message())),
    'smoothed pulse': _pulse_tips,
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--quick', action='store_true', help='hermite only, three steps')
    options = parser.parse_args(argv)
    methods = ('hermite',) if options.quick else ('hermite', 'hermite-exact')
    steps = (4, 2, 1) if options.quick else (4, 2, 1, 0.5)
    print('| maneuver | method | dt (ms) | max tip difference / peak | order |')
    print('|---|---|---|---|---|')
    for name, tips in MANEUVERS.items():
        for method in methods:
            reference = tips(SAMPLE / 64, method)
            peak = float(np.max(np.abs(reference)))
            previous = None
            for dt_ms in steps:
                error = float(np.max(np.abs(tips(dt_ms * 1e-3, method) - reference))) / peak
                order = f'{math.log2(previous / error):.2f}' if previous else ''
                print(f'| {name} | {method} | {dt_ms:g} | {error:.3e} | {order} |', flush=True)
                previous = error
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
