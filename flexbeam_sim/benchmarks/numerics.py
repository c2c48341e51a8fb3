"""
Measure the numerics of the beam models: python -m flexbeam_sim.benchmarks.numerics [--out F].

What issue 10 asks, each against the exact or a reference solution:

- the node's defaults (N = 20, dt = 1 ms, the default method) on the
  thesis pulse, driven as the node drives a trajectory (the hub angle at
  each step's end, linear between the pulse's edges): largest and RMS tip
  error against the exact modal solution;
- the peers' smooth maneuver with centrifugal stiffening, bare model
  (`methods.simulate`): largest tip error against the stiffened reference
  of benchmarks.peers, and the real-time factor (best of three runs);
- the phase error per period of modes 1-4 at 1, 2 and 4 ms: the 2-stage
  Gauss-Legendre steps (the Hermite model) against Newmark's average
  acceleration (the FD default weight), from the schemes' own frequency
  formulas and, for Gauss-Legendre, measured by stepping a free mode;
- the frequency error of modes 1-4 of the spatial discretisations, and
  the in-plane first frequency on a hub of radius 0 at mu = 10 and 50.

Writes a markdown report (default docs/numerics/measured.md).  The
machine is shared; wall times are best of three.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
import platform
import time

from flexbeam_sim.benchmarks import peers
from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.fd import scheme_frequency
from flexbeam_sim.model.fd import TRAPEZOIDAL_BETA
from flexbeam_sim.model.gauss_legendre import phase_error_per_period
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import cantilever_roots
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_response as exact_pulse
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import Scene
from flexbeam_sim.paths import default_beam_file
import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def log(msg):
    print(msg, flush=True)


def node_defaults_on_the_thesis_pulse(beam):
    """Plant with the node's defaults, the thesis pulse sampled at the step ends."""
    nd = beam.nondimensional()
    modes = ModalBeam.build(nd, 60)
    te = cancelling_final_time(modes.frequency[0], math.pi / 2, 6)
    rate = (math.pi / 2) / te
    profile = rectangular_pulse(rate, te)
    rows = []
    for method in (methods.DEFAULT_METHOD, 'fd-staggered'):
        for dt in (1e-3, 2e-3):
            plant = Plant(Scene.from_beam(beam), 20, dt, method)
            h = dt / beam.time_scale
            steps = int(round(1.2 * te / h))
            tip = [0.0]
            for j in range(1, steps + 1):
                plant.step_angle(float(profile.angle(j * h)))
                tip.append(plant.tip_deflection / beam.length)
            exact = exact_pulse(modes, rate, te, np.arange(steps + 1) * h).tip_deflection
            err_max, err_rms = methods.relative_error(tip, exact)
            rows.append((method, 20, dt, err_max, err_rms))
            log(f'  node defaults {method:12s} N=20 dt={dt * 1e3:g} ms: max {err_max:.3%} '
                f'rms {err_rms:.3%}')
    return rows


def smooth_stiffened_maneuver(beam, configurations):
    """Run the peers' maneuver with stiffening: error against the stiffened reference, RTF."""
    t_ref = np.arange(int(round(peers.END / peers.GRID)) + 1) * peers.GRID
    start = time.perf_counter()
    ref_tip = peers.Reference(beam, 10, stiffening=True).tip(t_ref)
    log(f'  stiffened reference: {time.perf_counter() - start:.1f} s')
    rows = []
    for method, n, dt in configurations:
        walls = []
        for _ in range(3):
            t, tip, wall = peers.run_fd(beam, n, dt, method, stiffening=True)
            walls.append(wall)
        err_max, err_rms = peers.errors(tip, t, t_ref, ref_tip)
        rtf = peers.END / min(walls)
        rows.append((method, n, dt, err_max, err_rms, rtf))
        log(f'  smooth stiffened {method:12s} N={n:3d} dt={dt * 1e3:g} ms: max {err_max:.4%} '
            f'rms {err_rms:.4%}  {rtf:.0f}x real time')
    return rows


def measured_phase_error(nd, mode, h, periods=4):
    """Step a free mode of the 20-element Hermite model; its phase after `periods`."""
    model = HermiteModel.build(nd, 20, h)
    w, shapes = model.modes(mode)
    w, shape = float(w[mode - 1]), shapes[:, mode - 1]
    state = model.initial_state()
    state.v = shape.copy()
    steps = int(round(periods * 2 * math.pi / w / h))
    for _ in range(steps):
        model.step_angle(state, 0.0)
    q = float(shape @ model.mass.matvec(state.v))
    q_rate = float(shape @ model.mass.matvec(state.v_rate))
    phase = math.atan2(-q_rate / w, q) - (w * steps * h) % (2 * math.pi)
    phase = (phase + math.pi) % (2 * math.pi) - math.pi
    return phase / (w * steps * h)


def phase_errors(beam):
    nd = beam.nondimensional()
    w = cantilever_roots(4) ** 2 * math.sqrt(nd.slenderness)
    rows = []
    for dt in (1e-3, 2e-3, 4e-3):
        h = dt / beam.time_scale
        for n in range(4):
            gauss = phase_error_per_period(float(w[n]), h)
            stepped = measured_phase_error(nd, n + 1, h)
            newmark = scheme_frequency(float(w[n]), h, TRAPEZOIDAL_BETA) / w[n] - 1.0
            rows.append((dt, n + 1, w[n] / beam.time_scale / (2 * math.pi), gauss, stepped,
                         newmark))
    return rows


def frequency_errors(beam):
    nd = beam.nondimensional()
    exact = cantilever_roots(4) ** 2 * math.sqrt(nd.slenderness)
    rows = []
    for method, n in (('hermite', 5), ('hermite', 10), ('hermite', 20), ('fd-staggered', 20),
                      ('fd-staggered', 40), ('fd-staggered', 80)):
        model = methods.compile_model(nd, n, 1.0, method)
        rows.append((method, n, model.natural_frequencies(4) / exact - 1.0))
    return rows


def in_plane_frequencies(beam):
    """Hub radius 0, spin mu sqrt(EI/(rho A L^4)); reference sqrt(flap^2 - mu^2)."""
    nd = dataclasses.replace(beam.nondimensional(), hub_radius=0.0)
    scale = math.sqrt(nd.slenderness)
    references = {10.0: None, 50.0: math.sqrt(51.0805 ** 2 - 50.0 ** 2)}
    # mu = 10: the model's own converged value (N = 64); finer grids lose digits to the
    # conditioning of the eigenproblem
    rows = []
    effects = Effects(centrifugal_stiffening=True)
    for mu, reference in references.items():
        if reference is None:
            reference = HermiteModel.build(nd, 64, 1.0, effects=effects).natural_frequencies(
                1, mu * scale)[0] / scale
        for method, n in (('hermite', 10), ('hermite', 20), ('hermite', 40),
                          ('fd-staggered', 20), ('fd-staggered', 40)):
            model = methods.compile_model(nd, n, 1.0, method, effects)
            got = model.natural_frequencies(1, mu * scale)[0] / scale
            rows.append((mu, method, n, got, reference, got / reference - 1.0))
    return rows


def report(path: Path, node, smooth, phases, freqs, in_plane):
    lines = ['# Numerics: measured', '',
             'Generated by `OPENBLAS_NUM_THREADS=1 python -m flexbeam_sim.benchmarks.numerics` '
             f'(Python {platform.python_version()}, {platform.machine()}; a 2-core machine shared '
             'with other jobs while it ran; wall times best of three).', '',
             "## The node's defaults on the thesis pulse", '',
             "Plant(thesis beam, N = 20, dt), hub angle at each step's end from the rectangular "
             'pulse (te = 4.98 s cancelling the first mode, 90 degrees), as the node drives a '
             'trajectory; tip against the exact modal solution (60 modes) over 1.2 te, '
             'relative to its peak.', '',
             '| method | N | dt (ms) | largest tip error | RMS tip error |',
             '|---|---|---|---|---|']
    lines += [f'| {m} | {n} | {dt * 1e3:g} | {e:.3%} | {r:.3%} |' for m, n, dt, e, r in node]
    lines += ['', "## The peers' smooth maneuver with centrifugal stiffening, bare model", '',
              '`methods.simulate` (compile included) against the stiffened reference of '
              '`benchmarks.peers` (Galerkin, 10 modes); largest and RMS tip error relative to the '
              'peak over 8 s; real-time factor = 8 s / best wall time of three runs.', '',
              '| method | N | dt (ms) | largest tip error | RMS tip error | real-time factor |',
              '|---|---|---|---|---|---|']
    lines += [f'| {m} | {n} | {dt * 1e3:g} | {e:.4%} | {r:.4%} | {f:.0f} |'
              for m, n, dt, e, r, f in smooth]
    lines += ['', '## Phase error per period, modes 1-4', '',
              'Relative frequency error of the time scheme on each cantilever mode (negative: the '
              'scheme rings slower). Gauss-Legendre: '
              '2 atan((w dt/2)/(1 - (w dt)^2/12))/(w dt) - 1, '
              'and measured by stepping a free mode of the 20-element model four periods. Newmark '
              "average acceleration (the FD schemes' weight beta = 1/4): from its recursion.", '',
              '| dt (ms) | mode | f (Hz) | Gauss-Legendre (formula) | Gauss-Legendre (stepped) | '
              'Newmark |', '|---|---|---|---|---|---|']
    lines += [f'| {dt * 1e3:g} | {n} | {f:.2f} | {g:+.2e} | {s:+.2e} | {nm:+.2e} |'
              for dt, n, f, g, s, nm in phases]
    lines += ['', '## Frequency error of the spatial discretisation, modes 1-4', '',
              'Generalised eigenproblem of each model against beta_n^2 sqrt(I*).', '',
              '| method | N | mode 1 | mode 2 | mode 3 | mode 4 |', '|---|---|---|---|---|---|']
    lines += [f'| {m} | {n} | ' + ' | '.join(f'{e:+.2e}' for e in err) + ' |'
              for m, n, err in freqs]
    lines += ['', '## In-plane first frequency, hub radius 0, centrifugal stiffening', '',
              'Units sqrt(EI/(rho A L^4)); spin mu in the same units. Reference at mu = 50: '
              'sqrt(51.0805^2 - 50^2) from the published flapwise value; at mu = 10 the Hermite '
              'model at N = 64 (test_model_hermite checks the order against the series oracle of '
              'test/oracles.py there).', '',
              '| mu | method | N | frequency | reference | error |', '|---|---|---|---|---|---|']
    lines += [f'| {mu:g} | {m} | {n} | {g:.5f} | {ref:.5f} | {e:+.3%} |'
              for mu, m, n, g, ref, e in in_plane]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('\n'.join(lines) + '\n')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'numerics' / 'measured.md')
    parser.add_argument('--quick', action='store_true', help='fewer configurations')
    args = parser.parse_args(argv)
    beam = load_beam(default_beam_file())
    log('node defaults on the thesis pulse')
    node = node_defaults_on_the_thesis_pulse(beam)
    log('smooth stiffened maneuver')
    if args.quick:
        configurations = [('hermite', 12, 4e-3)]
    else:
        configurations = [('hermite', n, dt) for n in (8, 10, 12, 16, 20) for dt in (4e-3, 2e-3)]
        configurations += [('fd-staggered', n, 2e-3) for n in (20, 40, 80)]
    smooth = smooth_stiffened_maneuver(beam, configurations)
    log('phase errors')
    phases = phase_errors(beam)
    log('frequencies')
    freqs = frequency_errors(beam)
    in_plane = in_plane_frequencies(beam)
    report(args.out, node, smooth, phases, freqs, in_plane)
    log(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
