"""
The large-deflection effect against a converged geometrically exact peer.

    python -m flexbeam_sim.benchmarks.large_deflection --peer-python /tmp/peervenv/bin/python
        [--quick] [--out docs/peers]

The thesis beam on its hub, the hub angle prescribed (peers.py's set-up):
the peers' smooth 90-degree maneuver, and a fast one whose tip deflection
nears 10 % of the length (the validity limit).  Exudyn's ANCF Cable2D
(geometrically exact, extensible) runs in the peer's own python
(`--peer-python`, a venv with Exudyn; never a package dependency) through
peers.run_exudyn, refined in elements and step until it stops changing;
its finest run is the reference.  Against it, in the same run: this
package's Hermite model with the large-deflection effect, and the linear
(centrifugally stiffened) Hermite model on the same grid and step.  The
gaps are the largest tip difference over the run relative to the
reference's peak.  Writes large_deflection.md, .csv and _traces.png.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.methods import simulate
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
# name -> (angle rad, final time s, ramp s, observed to s)
MANEUVERS = {
    'peers': (math.pi / 2, 4.9807, 0.05, 8.0),      # docs/peers': peak tip 5.7 % of L
    # observed until just before its stop: the start's ringing takes the tip near 10 % of L
    'fast': (math.pi / 2, 2.9, 0.05, 2.8),
}
# Exudyn's (elements, step s), coarse to fine: the last is the reference
EXUDYN = [(16, 5e-4), (32, 1e-3), (32, 5e-4), (32, 2.5e-4)]
EXUDYN_QUICK = [(32, 2e-3), (32, 1e-3)]
# ours: (elements, step s)
OURS = [(12, 2e-3), (12, 1e-3), (20, 1e-3)]
OURS_QUICK = [(12, 2e-3)]


def profile_of(name: str) -> tuple[SmoothedPulse, float]:
    angle, final, ramp, end = MANEUVERS[name]
    return SmoothedPulse(angle, final, ramp), end


def worker(maneuver: str, elements: int, dt: float, out: str) -> int:
    """Run Exudyn (in the peer's python) and save (t, tip, wall) to `out`."""
    from flexbeam_sim.benchmarks.peers import run_exudyn
    beam = load_beam(default_beam_file())
    profile, end = profile_of(maneuver)
    # residual mode 1: with the default (0) Newton fails at 0.5 ms, its residual being
    # dominated by the axial stiffness (docs/peers/large_deflection.md)
    t, tip, wall = run_exudyn(beam, elements, dt, profile=profile, end=end, residual_mode=1)
    np.savez(out, t=t, tip=tip, wall=wall)
    return 0


def run_peer(peer_python: str, maneuver: str, elements: int, dt: float):
    """Run one Exudyn configuration in the peer's own process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run.npz')
        path = str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', '')
        env = dict(os.environ, PYTHONPATH=path, OPENBLAS_NUM_THREADS='1')
        subprocess.run([peer_python, '-m', 'flexbeam_sim.benchmarks.large_deflection',
                        '--worker', maneuver, str(elements), repr(dt), out],
                       check=True, env=env, cwd=str(ROOT))
        data = np.load(out)
        return data['t'], data['tip'], float(data['wall'])


def run_ours(maneuver: str, elements: int, dt: float, large: bool):
    beam = load_beam(default_beam_file())
    T = beam.time_scale
    angle, final, ramp, end = MANEUVERS[maneuver]
    profile = SmoothedPulse(angle, final / T, ramp / T)
    effects = Effects(centrifugal_stiffening=True, large_deflection=large)
    start = time.perf_counter()
    sol = simulate(beam.nondimensional(), profile, end / T, grid_points=elements,
                   time_step=dt / T, effects=effects)
    wall = time.perf_counter() - start
    return sol.t * T, sol.tip_deflection * beam.length, wall


def richardson(peer: dict, confs: list):
    """
    Give the reference: the finest two steps' Richardson extrapolation (order 2).

    Exudyn's generalized-alpha is second order in time: with the finest run
    y(dt) and the one before it y(2 dt) on the same grid, y(dt) + (y(dt) -
    y(2 dt)) / 3 at the finest run's times.  Without such a pair, the finest run.
    """
    from scipy.interpolate import CubicSpline
    (e1, dt1), (e2, dt2) = confs[-2], confs[-1]
    t, tip, _ = peer[confs[-1]]
    if e1 != e2 or not math.isclose(dt1, 2 * dt2):
        return t, tip
    coarse_t, coarse_tip, _ = peer[confs[-2]]
    inside = (t >= coarse_t[0]) & (t <= coarse_t[-1])
    t, tip = t[inside], tip[inside]
    return t, tip + (tip - CubicSpline(coarse_t, coarse_tip)(t)) / 3.0


def gap(t, tip, ref_t, ref_tip) -> float:
    """Largest |tip - reference| over the run (reference interpolated), over its peak."""
    from scipy.interpolate import CubicSpline
    inside = (t >= ref_t[0]) & (t <= ref_t[-1])
    diff = tip[inside] - CubicSpline(ref_t, ref_tip)(t[inside])
    return float(np.max(np.abs(diff)) / np.max(np.abs(ref_tip)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--peer-python', help="a python with Exudyn (the peer's venv)")
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'peers'))
    parser.add_argument('--quick', action='store_true', help='two peer runs, one of ours')
    parser.add_argument('--maneuvers', nargs='+', choices=tuple(MANEUVERS),
                        default=list(MANEUVERS))
    parser.add_argument('--worker', nargs=4, metavar=('MANEUVER', 'ELEMENTS', 'DT', 'OUT'),
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        maneuver, elements, dt, out = args.worker
        return worker(maneuver, int(elements), float(dt), out)
    if not args.peer_python:
        parser.error('--peer-python is required (a python with Exudyn, e.g. /tmp/peervenv)')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    peer_confs = EXUDYN_QUICK if args.quick else EXUDYN
    our_confs = OURS_QUICK if args.quick else OURS
    results = {}
    for maneuver in args.maneuvers:
        print(f'== {maneuver}: {MANEUVERS[maneuver]}', flush=True)
        peer = {}
        for elements, dt in peer_confs:
            peer[(elements, dt)] = run_peer(args.peer_python, maneuver, elements, dt)
            t, tip, wall = peer[(elements, dt)]
            print(f'  Exudyn N={elements} dt={dt * 1e3:g} ms: peak {1e3 * np.max(np.abs(tip)):.4f}'
                  f' mm, {len(t)} samples, wall {wall:.1f} s', flush=True)
        ref_t, ref_tip = richardson(peer, peer_confs)
        finest_t, finest_tip, _ = peer[peer_confs[-1]]
        peak = float(np.max(np.abs(ref_tip)))
        convergence = [(e, dt, gap(*peer[(e, dt)][:2], ref_t, ref_tip))
                       for e, dt in peer_confs]
        order = math.log2(convergence[-3][2] / convergence[-2][2]) if len(peer_confs) > 3 \
            else math.nan
        for e, dt, g in convergence:
            print(f'  Exudyn N={e} dt={dt * 1e3:g} ms vs extrapolated: {100 * g:.4f} %',
                  flush=True)
        print(f'  observed time order of the last refinements: {order:.2f}', flush=True)
        ours = []
        for elements, dt in our_confs:
            row = {'elements': elements, 'dt': dt}
            for label, large in (('large', True), ('linear', False)):
                t, tip, wall = run_ours(maneuver, elements, dt, large)
                row[label] = gap(t, tip, ref_t, ref_tip)
                row[label + '_finest'] = gap(t, tip, finest_t, finest_tip)
                row[label + '_wall'] = wall
                row[label + '_trace'] = (t, tip)
            ours.append(row)
            print(f'  ours N={elements} dt={dt * 1e3:g} ms: large deflection '
                  f"{100 * row['large']:.4f} %, linear {100 * row['linear']:.4f} % "
                  f"(vs the finest run {100 * row['large_finest']:.4f} / "
                  f"{100 * row['linear_finest']:.4f} %) "
                  f"(wall {row['large_wall']:.1f} s / {row['linear_wall']:.1f} s)", flush=True)
        results[maneuver] = (peak, peer, convergence, ours, peer_confs[-1], order,
                             (ref_t, ref_tip))
        write(out, results, args)       # after each maneuver: a long run keeps what it has
    return 0


def write(out: Path, results: dict, args) -> None:
    with open(out / 'large_deflection.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['maneuver', 'simulator', 'elements', 'dt_s', 'max_gap_pct_of_peak', 'wall_s'])
        for maneuver, (peak, peer, convergence, ours, finest, _, _) in results.items():
            for e, dt, g in convergence:
                w.writerow([maneuver, 'Exudyn', e, dt, 100 * g, peer[(e, dt)][2]])
            for row in ours:
                for label in ('large', 'linear'):
                    w.writerow([maneuver, f'ours {label}', row['elements'], row['dt'],
                                100 * row[label], row[label + '_wall']])
    figure(out, results)
    command = ('python -m flexbeam_sim.benchmarks.large_deflection --peer-python '
               '/tmp/peervenv/bin/python' + (' --quick' if args.quick else ''))
    lines = ['# The large-deflection effect against a converged geometrically exact peer', '',
             f'Generated by `{command}` (the project venv; Exudyn 1.13.6 in the peer venv, run '
             'in its own process). All numbers below come from one run of that command, on a '
             'shared machine (2 cores, other jobs running): the wall times are indicative only.',
             '', "Set-up: docs/peers/peers.md's (thesis beam, hub angle prescribed, tip "
             'deflection in the turning frame), on two maneuvers (90 degrees with half-cosine '
             'ramps):', '']
    length = load_beam(default_beam_file()).length
    for maneuver, (peak, _, _, _, finest, _, _) in results.items():
        angle, final, ramp, end = MANEUVERS[maneuver]
        lines.append(f'- **{maneuver}**: te = {final:g} s, ramps {ramp:g} s, observed {end:g} s; '
                     f'converged peak tip {1e3 * peak:.3f} mm = {100 * peak / length:.2f} % of L.')
    lines += ['', 'The reference is Exudyn ANCF Cable2D (extensible, geometrically exact, no '
              'rotary inertia, as ours here) refined in elements and step until it stops '
              'changing; its generalized-alpha step is second order, so the reference is the '
              'Richardson extrapolation of the finest two steps (y(dt) + (y(dt) - y(2 dt)) / 3, '
              "the observed order is printed below). Exudyn's Newton runs with "
              '`newton.residualMode = 1`: with the default residual mode it fails at 0.5 ms '
              '("DYNAMIC SOLVER FAILED"), its residual dominated by the axial stiffness EA.']
    for maneuver, (peak, peer, convergence, ours, finest, order, _) in results.items():
        lines += ['', f'## {maneuver}', '', 'Exudyn, refined (largest tip difference from the '
                  'extrapolated reference, % of its peak; observed time order of the last '
                  f'refinements {order:.2f}):', '',
                  '| elements | dt (ms) | vs reference % | wall s |', '|---|---|---|---|']
        for e, dt, g in convergence:
            lines.append(f'| {e} | {1e3 * dt:g} | {100 * g:.4f} | {peer[(e, dt)][2]:.1f} |')
        lines += ['', 'Ours against the reference (largest tip difference, % of its peak; in '
                  'brackets against the finest Exudyn run itself): the large-deflection effect '
                  'and the linear stiffened model on the same grid and step, in the same run:', '',
                  '| elements | dt (ms) | large deflection % | linear % '
                  '| wall s (large / linear) |',
                  '|---|---|---|---|---|']
        for row in ours:
            lines.append(f"| {row['elements']} | {1e3 * row['dt']:g} | {100 * row['large']:.4f} "
                         f"({100 * row['large_finest']:.4f}) | {100 * row['linear']:.4f} "
                         f"({100 * row['linear_finest']:.4f}) | {row['large_wall']:.1f} / "
                         f"{row['linear_wall']:.1f} |")
    lines += ['', '![tip traces and gaps](large_deflection_traces.png)', '', NOTES]
    (out / 'large_deflection.md').write_text('\n'.join(lines) + '\n')


NOTES = """## What is compared

- Both beams are Euler-Bernoulli without rotary inertia (Cable2D has none; the effect runs with
  `rotary_inertia` off), clamped radially at the same hub radius r0 = 0.09525 m, driven by the
  same hub angle; the tip deflection is the tip's transverse position in the turning frame.
- Ours is inextensible, the peer extensible (EA = 1.15e6 N): the axial strain it can show is
  about 1e-8 here (docs/numerics.md, "Large deflections"), far below the gaps in the tables.
- The linear column is the linear Hermite model with centrifugal stiffening on the same grid
  and step: what the effect removes is its gap to the geometrically exact peer.
- Our time step holds the hub rate over each step (second order on a smooth maneuver, as the
  linear model's), so part of ours' gap at 2 ms is its own time error.
"""


def figure(out: Path, results: dict) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from scipy.interpolate import CubicSpline
    fig, axes = plt.subplots(2, len(results), figsize=(6 * len(results), 7), squeeze=False)
    for k, (maneuver, (peak, peer, _, ours, finest, _, ref)) in enumerate(results.items()):
        ref_t, ref_tip = ref
        spline = CubicSpline(ref_t, ref_tip)
        axes[0, k].plot(ref_t, 1e3 * ref_tip, 'k', lw=1.2,
                        label=f'Exudyn {finest[0]} el., extrapolated')
        row = ours[-1]
        for label, color in (('large', 'C0'), ('linear', 'C3')):
            t, tip = row[label + '_trace']
            name = 'large deflection' if label == 'large' else 'linear stiffened'
            axes[0, k].plot(t, 1e3 * tip, color, lw=0.7, ls='--', label=f'ours {name}')
            axes[1, k].plot(t, 100 * (tip - spline(t)) / peak, color, lw=0.7,
                            label=f"ours {name} N={row['elements']} "
                                  f"dt={1e3 * row['dt']:g} ms")
        axes[0, k].set_title(f'{maneuver} maneuver')
        axes[0, k].set_ylabel('tip deflection (mm)')
        axes[1, k].set_ylabel('minus Exudyn, % of peak')
        axes[1, k].set_xlabel('t (s)')
        for ax in axes[:, k]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'large_deflection_traces.png', dpi=110)
    plt.close(fig)


if __name__ == '__main__':
    sys.exit(main())
