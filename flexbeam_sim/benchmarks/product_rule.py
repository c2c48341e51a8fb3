"""
What a plain step is worth in dense multiply-adds: python -m flexbeam_sim.benchmarks.product_rule.

model/transition.py chooses between k plain steps and one k-step product
by counting operations, with one plain step counted as STEP_WORTH
multiply-adds of a dense product.  This prints, per method and grid, a
held step's wall time, a dense matrix-vector product's time per
multiply-add at that state size, their ratio (what a step is worth there)
and whether the rule and the timings agree on the spans the engine takes.
docs/realtime.md quotes the figures.
"""
from __future__ import annotations

import argparse
import timeit

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import finishes
from flexbeam_sim.model.transition import HeldRate
from flexbeam_sim.model.transition import MAX_PRODUCT_SIZE
from flexbeam_sim.model.transition import plan_pays_off
from flexbeam_sim.model.transition import PRODUCT_CALL
from flexbeam_sim.model.transition import STEP_WORTH
import numpy as np

SPANS = (2, 5, 10, 100, 1000)


def best(fn, number: int) -> float:
    """Best of five timings of `number` calls, seconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=5)) / number


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--grids', type=int, nargs='+', default=[10, 20, 40, 80, 160])
    parser.add_argument('--methods', nargs='+', default=['hermite', 'fd-staggered'])
    args = parser.parse_args(argv)
    scene = load_scene('scenes/thesis.yaml')
    big, small = (np.random.default_rng(0).standard_normal((n, n)) for n in (MAX_PRODUCT_SIZE, 4))
    per_madd = best(lambda: big @ big[0], 2000) / MAX_PRODUCT_SIZE ** 2
    call = best(lambda: small @ small[0], 20000)
    print(f'rule: STEP_WORTH = {STEP_WORTH}, PRODUCT_CALL = {PRODUCT_CALL} multiply-adds, '
          f'MAX_PRODUCT_SIZE = {MAX_PRODUCT_SIZE}')
    print(f'measured: {per_madd * 1e9:.3f} ns a multiply-add (size {MAX_PRODUCT_SIZE}), '
          f'a call {call * 1e6:.2f} us = {call / per_madd:.0f} multiply-adds')
    print('method        N  size  step us   worth   spans: rule / timed product cheaper')
    for method in args.methods:
        for n in args.grids:
            plant = Plant(scene, n, 1e-3, method)
            for _ in range(3):
                plant.step_velocity(0.3)
            size = len(plant.model.flat_state(plant.state))
            if size > MAX_PRODUCT_SIZE:
                continue
            step = best(lambda: plant.step_velocity(0.3), 200)
            y = np.random.default_rng(0).standard_normal((1, size))
            held = HeldRate(plant.model, plant.state, 0.3 * plant.beam.time_scale)
            finish = finishes(plant.model)
            verdicts = []
            for k in SPANS:
                plan = held._plan(k, finish)
                timed = best(lambda: plan.apply(y[0], 1.0), 200) < 0.5 * k * step
                rule = plan_pays_off(size, k, finish)
                verdicts.append(f'{k}:{"y" if rule else "n"}/{"y" if timed else "n"}')
            print(f'{method:12s} {n:3d} {size:5d} {step * 1e6:8.1f} {step / per_madd:7.0f}   '
                  + ' '.join(verdicts))


if __name__ == '__main__':
    main()
