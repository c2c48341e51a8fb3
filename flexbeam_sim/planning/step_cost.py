"""
What a model step costs in the node, counted (config/step_cost.csv), not timed.

The accuracy target ranks its candidates by this table, so it must not
depend on the load of the machine that wrote it.  A step is counted in the
multiply-adds of a dense product, the unit model/transition.py decides its
arithmetic in:

- a plain step: STEP_WORTH (an interpreted step's fixed cost) plus
  PLAIN_PER_ELEMENT for each number of the flat state (its banded solves
  and vector updates);
- at a held hub rate (a velocity command, the node's drive between
  commands) the engine takes each control period of k steps as one
  product of the flat state where `transition.plan_pays_off` says it
  counts fewer operations: rows x size + PRODUCT_CALL, the rows being the
  end state, the tip after each step and, where the model finishes a held
  step, the momentum form; else k plain steps;
- a torque drive takes no products (its step is not linear in the state).

Converted to time by one constant, MADD_NS (docs/realtime.md, measured by
`python -m flexbeam_sim.benchmarks.product_rule`).  What it leaves out:
building a held rate's map (about one step per unknown, once per rate), a
rate that changes every period (then every step is plain), and the heavier
arithmetic of extended-precision steps on fine Hermite grids.
`python -m flexbeam_sim.tools.study` writes the table; the study's own
figure shows measured costs beside it.
"""
from __future__ import annotations

import csv
from pathlib import Path

from flexbeam_sim.model import methods
from flexbeam_sim.model import transition

TABLE = 'step_cost.csv'
CONTROL_PERIOD = 0.01       # s, the node's default publish period (100 Hz)
PLAIN_PER_ELEMENT = 100     # multiply-adds of a plain step per number of the flat state
MADD_NS = 0.266             # ns of wall time per multiply-add (benchmarks/product_rule.py)
DRIVES = ('velocity', 'torque')
FIELDS = ('method', 'grid_points', 'time_step_ms', 'drive', 'unknowns', 'multiply_adds_per_step',
          'us_per_step')


def plain_step(size: int) -> float:
    """Give the multiply-adds a plain step of a flat state of `size` numbers is counted."""
    return transition.STEP_WORTH + PLAIN_PER_ELEMENT * size


def per_step(model, time_step: float, drive: str) -> float:
    """
    Give the multiply-adds counted per step of `model` at `time_step` s under `drive`.

    Over one control period of the node, as the engine takes it (module docstring).
    """
    size = transition.product_size(model)
    plain = plain_step(size)
    k = int(CONTROL_PERIOD / time_step + 1e-9)
    if drive != 'velocity' or not transition.takes_products(model) or k < 2:
        return plain
    finish = transition.finishes(model)
    if not transition.plan_pays_off(size, k, finish):
        return plain
    rows = size + k + (2 * size if finish else 0)
    return (rows * size + transition.PRODUCT_CALL) / k


def rows(scene, grids, time_steps) -> list[dict]:
    """Give the table's rows for every method that models `scene`, on `grids` at `time_steps`."""
    out = []
    for method in methods.METHODS:
        for n in grids:
            if methods.grid_refusal(method, n) is not None:
                continue
            for dt in time_steps:
                model = methods.compile_scene(scene, n, dt / scene.beam.time_scale, method)
                for drive in DRIVES:
                    if drive == 'torque' and method in methods.HELD_EXACT:
                        continue      # its exact held flow does not drive a torque scene
                    count = per_step(model, dt, drive)
                    out.append({'method': method, 'grid_points': n,
                                'time_step_ms': f'{dt * 1e3:g}', 'drive': drive,
                                'unknowns': model.unknowns,
                                'multiply_adds_per_step': f'{count:.0f}',
                                'us_per_step': f'{count * MADD_NS * 1e-3:.4f}'})
    return out


def write(path: Path, table: list[dict]) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, FIELDS)
        writer.writeheader()
        writer.writerows(table)


def read(path: Path) -> dict:
    """Give {(method, grid_points, time_step_ms, drive): seconds per step} from the table."""
    with open(path, newline='') as f:
        return {(r['method'], int(r['grid_points']), float(r['time_step_ms']), r['drive']):
                float(r['us_per_step']) * 1e-6 for r in csv.DictReader(f)}
