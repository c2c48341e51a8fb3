"""
Print how close the Gauss steps come to the exact held-stretch flow (docs/numerics.md).

    OPENBLAS_NUM_THREADS=1 python -m flexbeam_sim.benchmarks.exact_held

The N = 20 thesis pulse over 1.2 te (its edges fall inside steps): the
exponential held scheme at 1 ms and at 0.25 ms, and the Gauss steps at
1 ms / k, compared at the multiples of 1 ms, relative to the peak tip.
Then the same pulse through the engine as the node runs it (the trajectory
node's pair of points at each edge), hermite-exact at 1 ms and hermite at
1 ms / k.
"""
import math
from types import SimpleNamespace

from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.paths import config_dir
from flexbeam_sim.planning.edges import held_rate_points
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import TRAJECTORY
import numpy as np


def engine_tip(scene, te_s, method, k):
    """Give the pulse's tip at every 1 ms through the engine, by steps of 1 ms / k."""
    def point(ns, p, v):
        stamp = SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9)
        return SimpleNamespace(time_from_start=stamp, positions=[p], velocities=[v],
                               accelerations=[], effort=[])
    engine = Engine(Plant(scene, 20, 1e-3 / k, method), Limits(0.0, 0.0))
    points = held_rate_points((0.0, te_s), ((math.pi / 2) / te_s, 0.0))
    engine.command(TRAJECTORY, SimpleNamespace(
        joint_names=['hub'], points=[point(*p) for p in points]))
    tip = [0.0]
    for _ in range(int(1.2 * te_s / 1e-3)):
        engine.advance(k)
        tip.append(engine.plant.model.tip_deflection(engine.plant.state))
    return np.array(tip)


def main() -> None:
    scene = load_scene(config_dir() / 'scenes' / 'thesis.yaml')
    beam = scene.beam
    nd = beam.nondimensional()
    ms = 1e-3 / beam.time_scale
    te = cancelling_final_time(ModalBeam.build(nd, 8).frequency[0], math.pi / 2, 6)
    profile = rectangular_pulse((math.pi / 2) / te, te)

    def tip(scheme, k):
        model = HermiteModel.build(nd, 20, ms / k, held_scheme=scheme)
        run = drive_profile(model, profile, int(round(1.2 * te / (ms / k))))
        return np.asarray(run.tip)[::k]

    def difference(a, b):
        n = min(len(a), len(b))
        return np.abs(a[:n] - b[:n]).max() / np.abs(b[:n]).max()
    exact = tip('exponential', 1)
    print(f'te / 1 ms = {te / ms:.3f} (the edges fall inside steps)')
    print('| run | largest difference from the exponential at 1 ms / peak |')
    print('|---|---|')
    print(f'| exponential, 0.25 ms | {difference(tip("exponential", 4), exact):.1e} |')
    for k in (1, 2, 4, 8, 16):
        print(f'| gauss, 1/{k} ms | {difference(tip("gauss", k), exact):.2e} |', flush=True)
    print('| through the engine | largest difference from the exponential at 1 ms / peak |')
    print('|---|---|')
    runs = [('hermite-exact', 1)] + [('hermite', k) for k in (1, 2, 4, 8)]
    for method, k in runs:
        got = difference(engine_tip(scene, te * beam.time_scale, method, k), exact)
        print(f'| {method}, 1/{k} ms | {got:.2e} |', flush=True)


if __name__ == '__main__':
    main()
