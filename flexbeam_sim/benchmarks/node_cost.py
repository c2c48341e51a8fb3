"""
The node's cost beside the Simulator's: python -m flexbeam_sim.benchmarks.node_cost.

    [--duration 5] [--out docs/study/node_cost.md]

The study (tools/study.py) charges each run the cost of
`flexbeam_sim.Simulator` with outputs at 100 Hz, the class the `sim` node
runs.  This checks that stand-in against the node itself, on a few models:
the `sim` node free-running (real_time_factor 0) with outputs at 100 Hz and
a /clock subscriber in a second process (benchmarks.realtime's Run), and
the Simulator with the same method, grid, step and a held velocity
/clock the one output wanted: stepped a period at a time (`step`, the
command each period as a controller would, and once), and ticked
free-running as the node's timer ticks it (`tick`, what the study
charges); in turn, in one run.  Wall time per simulated second, and their ratio.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import time

from flexbeam_sim import Simulator
from flexbeam_sim.benchmarks import realtime
from flexbeam_sim.tools import study

ROOT = Path(__file__).resolve().parents[2]
# (method, N, dt s): the study's fast corner and the node's defaults
MODELS = (('hermite', 12, 4e-3), ('hermite', 20, 1e-3), ('hermite-exact', 20, 1e-3),
          ('fd-staggered', 40, 1e-3))
RATE = 100.0          # Hz, outputs
VELOCITY = 0.3        # rad/s held


def simulator_cost(method: str, n: int, dt: float, duration: float, every: bool) -> float:
    sim = Simulator(scene='scenes/thesis.yaml', method=method, grid_points=n, time_step=dt,
                    publish_rate=RATE, real_time_factor=0.0)
    sim.sinks.append(lambda output, ns, values: None)
    sim.wanted = lambda name: name == '/clock'      # as the node with a /clock subscriber
    sim.reset()
    periods = int(round(duration * RATE))
    start = time.perf_counter()
    sim.step(velocity=VELOCITY)
    for _ in range(periods - 1):
        sim.step(velocity=VELOCITY if every else None)
    return (time.perf_counter() - start) / duration


def ticked_cost(method: str, n: int, dt: float, duration: float) -> float:
    """Give the Simulator's cost ticked free-running as the node ticks it (study.ticked_cost)."""
    return study.ticked_cost('scenes/thesis.yaml', method, n, dt, VELOCITY, duration)


def node_cost(domain: int, method: str, n: int, dt: float, duration: float, tag: str) -> float:
    run = realtime.Run(domain, {'real_time_factor': 0.0, 'stop_time': duration,
                                'grid_points': n, 'time_step': dt, 'method': method,
                                'publish_rate': RATE}, 'clock', tag)
    try:
        run.node.engine.command('velocity', VELOCITY)
        start = time.perf_counter()
        run.spin_until(duration, dt)
        wall = time.perf_counter() - start
    finally:
        run.close()
    return wall / run.node.simulation_time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='simulated s per run')
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'study' / 'node_cost.md')
    args = parser.parse_args(argv)
    domain = realtime._domain()
    load = os.getloadavg()
    lines = ['# The node against the Simulator the study charges', '',
             'Made by `OPENBLAS_NUM_THREADS=1 python -m flexbeam_sim.benchmarks.node_cost '
             f'--duration {args.duration:g}` (one run; shared machine, '
             f'load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the start on '
             f'{os.cpu_count()} cores). The `sim` node free-running with outputs at {RATE:g} Hz '
             'and a /clock subscriber in another process, and `flexbeam_sim.Simulator` with '
             'the same model, /clock the one output wanted, stepped a period at a time and '
             f'ticked as the node ticks it, all holding {VELOCITY:g} rad/s for '
             f'{args.duration:g} simulated s. Wall ms per simulated s.', '',
             '| method | N | dt (ms) | node | Simulator, command each period | Simulator, '
             'command once | Simulator, ticked as the node | node / ticked |',
             '|---|---|---|---|---|---|---|---|']
    for k, (method, n, dt) in enumerate(MODELS):
        sim = simulator_cost(method, n, dt, args.duration, True)
        once = simulator_cost(method, n, dt, args.duration, False)
        ticked = ticked_cost(method, n, dt, args.duration)
        node = node_cost(domain, method, n, dt, args.duration, f'm{k}')
        lines.append(f'| {method} | {n} | {dt * 1e3:g} | {node * 1e3:.1f} | {sim * 1e3:.1f} | '
                     f'{once * 1e3:.1f} | {ticked * 1e3:.1f} | {node / ticked:.2f} |')
        print(lines[-1], flush=True)
    load = os.getloadavg()
    lines += ['', f'Load average at the end: {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}.']
    args.out.write_text('\n'.join(lines) + '\n')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
