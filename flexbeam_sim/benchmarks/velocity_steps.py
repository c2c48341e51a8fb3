"""
Print the peak tip deflection after one velocity step from rest, per step size.

    python -m flexbeam_sim.benchmarks.velocity_steps [SCENE] [RATE ...]

Explicit (large) limits, so the derived ones do not refuse the steps: the
figures show where a single step faults the model (docs/robustness.md).
"""
import sys

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits

SECONDS = 10.0


def peak_after_step(scene: str, rate: float) -> str:
    engine = Engine(Plant(load_scene(scene), 20, 1e-3), Limits(1e3, 1e4))
    engine.command('velocity', rate)
    peak = 0.0
    for _ in range(int(SECONDS / engine.plant.time_step)):
        if not engine.step():
            return engine.fault
        peak = max(peak, abs(engine.plant.tip_deflection))
    return f'peak tip {peak / engine.plant.beam.length:.1%} of L over {SECONDS:g} s'


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    scene = argv[0] if argv else 'scenes/thesis.yaml'
    for rate in [float(r) for r in argv[1:]] or [0.25, 0.5, 1.0, 3.8]:
        print(f'{scene}: step to {rate:g} rad/s: {peak_after_step(scene, rate)}', flush=True)


if __name__ == '__main__':
    main()
