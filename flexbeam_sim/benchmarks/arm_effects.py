"""
Cost of the ideal scenes' engine step here and in another checkout (arm effects off).

    python -m flexbeam_sim.benchmarks.arm_effects OTHER_CHECKOUT [--rounds 8] [--steps 4000]

Times `Engine.step` for the thesis scene (velocity drive) and the payload
scene (torque drive) in this checkout and in OTHER_CHECKOUT (e.g. a commit
before the arm effects, from `git archive`), in interleaved subprocesses so
a slow spell of the machine hits both, and prints the best of each.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys

_TIMER = r"""
import json, sys, time
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import Engine, Limits
steps, out = int(sys.argv[1]), {}
for name, kind, value in (('thesis', 'velocity', 0.3), ('payload', 'torque', 0.01)):
    best = float('inf')
    for _ in range(3):
        engine = Engine(Plant(load_scene(f'scenes/{name}.yaml'), 20, 1e-3), Limits(10.0, 10.0))
        engine.command(kind, value)
        start = time.perf_counter()
        for _ in range(steps):
            engine.step()
        best = min(best, (time.perf_counter() - start) / steps)
    out[name] = best
print(json.dumps(out))
"""


def _time(checkout: Path, steps: int) -> dict:
    env = {**os.environ, 'PYTHONPATH': str(checkout)}
    done = subprocess.run([sys.executable, '-c', _TIMER, str(steps)], cwd=checkout, env=env,
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('other', type=Path, help='another checkout of flexbeam_sim')
    parser.add_argument('--rounds', type=int, default=8)
    parser.add_argument('--steps', type=int, default=4000)
    args = parser.parse_args(argv)
    here = Path(__file__).resolve().parents[2]
    best = {'other': {}, 'here': {}}
    for k in range(args.rounds):
        for label, checkout in (('other', args.other.resolve()), ('here', here)):
            for name, cost in _time(checkout, args.steps).items():
                best[label][name] = min(best[label].get(name, float('inf')), cost)
        print(f'round {k + 1} of {args.rounds}', file=sys.stderr)
    print(f'best of {args.rounds} rounds of 3 x {args.steps} engine steps, N = 20, dt = 1 ms')
    print('| scene | other (us) | here (us) |')
    print('|---|---|---|')
    for name in best['here']:
        print(f"| {name} | {best['other'][name] * 1e6:.1f} | {best['here'][name] * 1e6:.1f} |")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
