"""
The geometrically exact reference of the study: converged Exudyn ANCF on the study's maneuvers.

Run in the peer's own venv (Exudyn is never a dependency of the package):

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD nice /tmp/peervenv/bin/python
        -m flexbeam_sim.benchmarks.exact_reference [--maneuvers smooth fast ...]
        [--elements 16 32] [--steps 1e-3 5e-4] [--tolerance 1e-5]
        [--out docs/study/exact_reference.npz]

For every maneuver of planning.model_form.REFERENCE_MANEUVERS, Exudyn's
ANCF Cable2D beam (benchmarks.peers.run_exudyn: the first node driven along
the hub) is run on each number of elements at each time step; the tip's
transverse deflection in the rotating frame is kept on a 1 ms grid.  The
reference (`reference`) is the finest grid, corrected in time by a ladder
of steps on a coarser grid, extrapolated at the order its three shortest
steps show (generalized alpha falls short of its second order here); the
md beside the file gives each maneuver's convergence (space: the two grids
at one step; time: the ladder's two shortest steps; what the
extrapolation moved).  Runs already in --out are kept and not repeated, so the ladder can
be run in pieces.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import time

from flexbeam_sim.benchmarks.peers import run_exudyn
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning.model_form import REFERENCE_MANEUVERS
import numpy as np
from scipy.interpolate import CubicSpline

SAMPLE = 1e-3          # s, the stored grid
ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / 'docs' / 'study' / 'exact_reference.npz'


def key(maneuver: str, elements: int, dt: float) -> str:
    return f'{maneuver}|{elements}|{dt:.3e}'


def load(path: Path) -> dict:
    if not path.exists():
        return {}
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def run_one(beam, maneuver, elements: int, dt: float, tolerance: float = 1e-5) -> np.ndarray:
    """Give the tip deflection (m) on the SAMPLE grid over the maneuver."""
    try:
        t, tip, _ = run_exudyn(beam, elements, dt, relative_tolerance=tolerance,
                               profile=maneuver.profile(), end=maneuver.end)
    except Exception as err:      # exudyn.SolverError: its modified Newton gave up
        print(f'{maneuver.name} {elements} elements {dt:g} s: {err}; again with full Newton',
              file=sys.stderr, flush=True)
        t, tip, _ = run_exudyn(beam, elements, dt, relative_tolerance=tolerance,
                               profile=maneuver.profile(), end=maneuver.end,
                               modified_newton=False)
    grid = np.arange(0.0, maneuver.end + 0.5 * SAMPLE, SAMPLE)
    if t[0] > 0.0:
        t, tip = np.concatenate([[0.0], t]), np.concatenate([[0.0], tip])
    return CubicSpline(t, tip)(np.clip(grid, t[0], t[-1]))


def _gap(a, b, peak) -> float:
    return float(np.max(np.abs(a - b))) / peak


def reference(runs: dict, name: str, order_hint: float = 0.0):
    """
    Give (tip, space gap, time gap, extrapolation shift, label) of a maneuver, or None.

    The time ladder is the grid run at the most steps: its shortest step,
    extrapolated at the order its three shortest steps show.  Where a finer
    grid ran at one of the ladder's steps, the reference is that run plus
    the ladder's time correction from that step (the time error of the low
    modes that carry the tip hardly depends on the grid).
    """
    mine = {(int(e), float(d)): v for (m, e, d), v in
            ((tuple(k.split('|')), v) for k, v in runs.items()) if m == name}
    if not mine:
        return None
    grids = sorted({e for e, _ in mine})
    ladder = max(grids, key=lambda g: (sum(e == g for e, _ in mine), -g))
    steps = sorted(d for e, d in mine if e == ladder)
    fine = mine[(ladder, steps[0])]
    peak = float(np.max(np.abs(fine)))
    space = time_gap = shift = float('nan')
    tip, label = fine, f'{ladder} elements at {steps[0] * 1e3:g} ms'
    if len(steps) > 1:
        time_gap = _gap(fine, mine[(ladder, steps[1])], peak)
    if len(steps) > 2:
        mid, coarse = (mine[(ladder, d)] for d in steps[1:3])
        ratio = steps[1] / steps[0]
        order = ladder_order(runs, name)
        tip = fine + (fine - mid) / (ratio ** order - 1.0)
        shift = _gap(tip, fine, peak)
        label += (f', extrapolated in time at the order {order:.2f} that '
                  f'{steps[1] * 1e3:g} and {steps[2] * 1e3:g} ms show')
    if len(steps) == 2 and order_hint:
        # two steps: extrapolated at the order another maneuver's longer ladder shows
        coarse = mine[(ladder, steps[1])]
        ratio = steps[1] / steps[0]
        tip = fine + (fine - coarse) / (ratio ** order_hint - 1.0)
        shift = _gap(tip, fine, peak)
        label += (f', extrapolated in time from {steps[1] * 1e3:g} ms at the order '
                  f'{order_hint:.2f} that the longest ladder shows')
    finer = [(e, d) for e, d in mine if e > ladder and d in steps]
    if finer:
        e, d = max(finer, key=lambda k: (k[0], -k[1]))
        space = _gap(mine[(e, d)], mine[(ladder, d)], peak)
        tip = mine[(e, d)] + (tip - mine[(ladder, d)])
        label = (f'{e} elements at {d * 1e3:g} ms, corrected in time by the {ladder}-element '
                 f'ladder ({label})')
    return tip, space, time_gap, shift, label


def ladder_order(runs: dict, name: str) -> float:
    """Give the order in time the three shortest steps of a maneuver's ladder show (0: none)."""
    mine = {(int(e), float(d)): v for (n, e, d), v in
            ((tuple(k.split('|')), v) for k, v in runs.items()) if n == name}
    if not mine:
        return 0.0
    grids = sorted({e for e, _ in mine})
    ladder = max(grids, key=lambda g: (sum(e == g for e, _ in mine), -g))
    steps = sorted(d for e, d in mine if e == ladder)
    if len(steps) < 3:
        return 0.0
    fine, mid, coarse = (mine[(ladder, d)] for d in steps[:3])
    return math.log(np.max(np.abs(mid - coarse)) / np.max(np.abs(fine - mid))) \
        / math.log(steps[1] / steps[0])


def longest_ladder_order(runs: dict) -> float:
    """Give the order of the maneuver with the most steps on one grid."""
    names = {k.split('|')[0] for k in runs}
    best = max(names, key=lambda n: len({k for k in runs if k.startswith(n + '|')}))
    return ladder_order(runs, best)


def borrowed(runs: dict, name: str, got):
    """
    Correct a maneuver run at one step only by the time correction of a sibling's ladder.

    A sibling turns through another angle in the same time with the same
    ramps; its correction (ladder extrapolated minus its run at that step)
    scaled by the angle ratio stands for this one's: the motion is linear to
    within the gap measured, so its time error scales with the angle.
    """
    m = REFERENCE_MANEUVERS[name]
    mine = {(int(e), float(d)): v for (n, e, d), v in
            ((tuple(k.split('|')), v) for k, v in runs.items()) if n == name}
    if len({d for _, d in mine}) > 1:
        return got
    (e, d), tip = max(mine.items())
    for other, o in REFERENCE_MANEUVERS.items():
        if other == name or (o.final_time, o.ramp, o.end) != (m.final_time, m.ramp, m.end):
            continue
        theirs = reference(runs, other)
        key = f'{other}|{e}|{d:.3e}'
        if theirs is None or key not in runs or math.isnan(theirs[3]):
            continue
        scale = m.angle / o.angle
        corrected = tip + scale * (theirs[0] - runs[key])
        peak = float(np.max(np.abs(tip)))
        return (corrected, got[1], float('nan'), _gap(corrected, tip, peak),
                f"{e} elements at {d * 1e3:g} ms, corrected in time by {other}'s correction "
                f'scaled by the angle ratio {scale:.3g}')
    return got


def write(path: Path, runs: dict, beam, walls: dict) -> None:
    arrays = dict(runs)
    lines = ['# Geometrically exact reference (converged Exudyn ANCF Cable2D)', '',
             'Made by `OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD /tmp/peervenv/bin/python -m '
             'flexbeam_sim.benchmarks.exact_reference` (Exudyn 1.13.6 in its own venv; the '
             'machine was shared). File: exact_reference.npz; `t` the 1 ms grid (s), '
             '`tip|<maneuver>` the reference tip deflection (m, transverse, rotating frame), '
             '`<maneuver>|<elements>|<dt>` every run.', '',
             f'Beam: config/beam_thesis.yaml, L = {beam.length} m. Gaps relative to the '
             "reference's peak, largest over the run.", '',
             '| maneuver | angle (deg) | te (s) | ramp (s) | peak tip (mm) | peak / L | reference '
             '| space: the two grids at one step | time: the ladder’s two shortest steps '
             '| extrapolation moved |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for name, m in REFERENCE_MANEUVERS.items():
        got = reference(runs, name, longest_ladder_order(runs))
        if got is None:
            continue
        got = borrowed(runs, name, got)
        tip, space, time_gap, shift, label = got
        arrays[f'tip|{name}'] = tip
        peak = float(np.max(np.abs(tip)))
        lines.append(f'| {name} | {np.degrees(m.angle):.4g} | {m.final_time:.4f} | {m.ramp:g} | '
                     f'{peak * 1e3:.3f} | {peak / beam.length:.4f} | {label} | {space:.2e} | '
                     f'{time_gap:.2e} | {shift:.2e} |')
    lines += ['', 'Wall seconds of each run (shared machine): ' + ', '.join(
        f'{k} {v:.0f}' for k, v in walls.items())]
    longest = max(m.end for m in REFERENCE_MANEUVERS.values())
    arrays['t'] = np.arange(0.0, longest + 0.5 * SAMPLE, SAMPLE)
    np.savez_compressed(path, **arrays)
    path.with_suffix('.md').write_text('\n'.join(lines) + '\n')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--maneuvers', nargs='+', default=list(REFERENCE_MANEUVERS),
                        choices=list(REFERENCE_MANEUVERS))
    parser.add_argument('--elements', type=int, nargs='+', default=[16, 32])
    parser.add_argument('--steps', type=float, nargs='+', default=[1e-3, 5e-4])
    parser.add_argument('--tolerance', type=float, default=1e-5,
                        help="Newton's relative tolerance (fine grids at short steps need 1e-4)")
    parser.add_argument('--out', type=Path, default=OUT)
    args = parser.parse_args(argv)
    beam = load_beam(default_beam_file())
    runs = {k: v for k, v in load(args.out).items() if k.count('|') == 2}
    walls = {}
    for name in args.maneuvers:
        for elements in args.elements:
            for dt in args.steps:
                k = key(name, elements, dt)
                if k in runs:
                    continue
                start = time.perf_counter()
                runs[k] = run_one(beam, REFERENCE_MANEUVERS[name], elements, dt, args.tolerance)
                walls[k] = time.perf_counter() - start
                print(f'{k}: peak {np.max(np.abs(runs[k])) * 1e3:.3f} mm, '
                      f'{walls[k]:.0f} s wall', file=sys.stderr, flush=True)
                write(args.out, runs, beam, walls)
    write(args.out, runs, beam, walls)
    print(args.out.with_suffix('.md').read_text())
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
