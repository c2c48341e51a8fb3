"""
Reproduce the thesis's results: Plots 1-4 and a table of numbers.

    python -m flexbeam_sim.tools.thesis [--out DIR]

The thesis case: the aluminium beam of chapter 6, a rectangular velocity
pulse through 90 degrees whose length cancels the first mode with k = 6
(six first-mode oscillations in the forced phase), solved by the 8-term
series (Plot 1) and by the finite-difference scheme with N = 20, M = 5000
(Plot 2), run for 6000 steps as the thesis's program does.
"""
from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
import math
from pathlib import Path
import sys

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_residual_amplitude
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np

THESIS = {'final_time': 33457.35, 'slenderness': 1.0288e-7, 'hub_inertia': 0.091146,
          'hub_radius': 0.125, 'first_frequency_hz': 1.2, 'series_terms': 8, 'grid_points': 20,
          'steps_to_te': 5000, 'total_steps': 6000}
ANGLE = math.pi / 2
K_INDEX = 6


@dataclass
class ThesisCase:
    beam: object            # NondimensionalBeam
    time_scale: float
    final_time: float
    rate: float
    modes: ModalBeam

    @classmethod
    def build(cls, beam_file=None) -> 'ThesisCase':
        beam_si = load_beam(beam_file or default_beam_file())
        beam = beam_si.nondimensional()
        modes = ModalBeam.build(beam, THESIS['series_terms'])
        te = cancelling_final_time(modes.frequency[0], ANGLE, K_INDEX)
        return cls(beam, beam_si.time_scale, te, ANGLE / te, modes)

    @property
    def time_step(self) -> float:
        return self.final_time / THESIS['steps_to_te']

    @property
    def end_time(self) -> float:
        return THESIS['total_steps'] * self.time_step


def run(out_dir: Path, log=print) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    case = ThesisCase.build()
    profile = rectangular_pulse(case.rate, case.final_time)
    log(f'thesis case: te* = {case.final_time:.2f}, rate* = {case.rate:.6e}, '
        f"dt* = {case.time_step:.4f}, {THESIS['total_steps']} steps")
    series = methods.exact_solution(case.beam, profile, case.end_time, time_step=case.time_step,
                                    n_modes=THESIS['series_terms'])
    solutions = {'series (8 terms)': series}
    for name in ('thesis', 'fd-staggered'):
        log(f"  finite differences, method '{name}' ...")
        solutions[name] = methods.simulate(
            case.beam, profile, case.end_time, name, grid_points=THESIS['grid_points'],
            time_step=case.time_step,
            progress=lambda f: log(f'    {f:4.0%}', end='\r') if sys.stdout.isatty() else None)
    reference = methods.exact_solution(case.beam, profile, case.end_time,
                                       time_step=case.time_step, n_modes=60)
    figures = _plot(case, solutions, reference, out_dir)
    rows = _table(case, solutions, reference)
    rows += _own_final_time_rows(case)
    table_md = out_dir / 'thesis_table.md'
    table_csv = out_dir / 'thesis_table.csv'
    _write_table(rows, table_md, table_csv)
    log(table_md.read_text())
    log('  convergence against the exact solution ...')
    convergence = _convergence(case)
    conv_md = out_dir / 'convergence.md'
    conv_md.write_text(convergence)
    log(convergence)
    for path in [*figures, table_md, table_csv, conv_md]:
        log(f'wrote {path}')
    return {'rows': rows, 'figures': figures, 'solutions': solutions}


def _table(case, solutions, reference):
    w1 = case.modes.frequency[0]
    thesis_w1 = 1.8751041 ** 2 * math.sqrt(THESIS['slenderness'])
    fd = solutions['fd-staggered']
    th = solutions['thesis']
    rows = [
        ('te* (nondimensional final time)', f"{THESIS['final_time']:.2f}",
         f'{case.final_time:.2f}',
         'from I* = 1.028862e-7 of the SI data; the thesis rounded I* to 1.0288e-7'),
        ('te (s)', '-', f'{case.final_time * case.time_scale:.4f}', ''),
        ('rate* = w1*/sqrt(1+16k^2)', f'{thesis_w1 / math.sqrt(1 + 16 * K_INDEX ** 2):.6e}',
         f'{case.rate:.6e}', 'thesis value computed from its I*'),
        ('rate (rad/s)', '-', f'{case.rate / case.time_scale:.5f}', ''),
        ('first natural frequency f1 (Hz)', 'about 1.2',
         f'{w1 / case.time_scale / (2 * math.pi):.4f}', 'exact cantilever'),
        ('f1 of the FD grid, N = 20 (Hz)', '-',
         f'{methods.fd_modes(fd.model, 1)[0][0] / case.time_scale / (2 * math.pi):.4f}',
         'published matrix'),
        ('peak tip deflection v*(1) (series, 8 terms)', 'plot only',
         f"{methods.peak(solutions['series (8 terms)'].tip_deflection):.5f}", ''),
        ('peak tip deflection v*(1) (exact, 60 terms)', 'plot only',
         f'{methods.peak(reference.tip_deflection):.5f}', ''),
        ('peak tip deflection, thesis FD (N=20, M=5000)', 'plot only',
         f'{methods.peak(th.tip_deflection):.5f}', ''),
        ('peak tip deflection, our FD (N=20, M=5000)', 'plot only',
         f'{methods.peak(fd.tip_deflection):.5f}', ''),
    ]
    exact = pulse_residual_amplitude(ModalBeam.build(case.beam, 4), case.rate, case.final_time)
    for n in range(4):
        rows.append((f'residual amplitude of mode {n + 1} after te (q*)',
                     'zero' if n == 0 else '-',
                     f'exact {exact[n]:.3e}; thesis FD {th.residual[n]:.3e}; '
                     f'our FD {fd.residual[n]:.3e}',
                     "FD measured by projecting on the grid's own modes at the end of the run"))
    return rows


def _non_cancelling_time(case) -> float:
    """Half-way between two cancelling times: the largest first-mode residual."""
    phase = math.sqrt(4 * (K_INDEX + 0.5) ** 2 * math.pi ** 2 + ANGLE ** 2)
    return phase / case.modes.frequency[0]


def _own_final_time_rows(case):
    """
    Return rows of each FD method's first-mode residual at three final times.

    The te computed from its own grid's first frequency and the exact te, each against
    a non-cancelling te.
    """
    rows = []
    for name in ('thesis', 'fd-staggered'):
        te_own = methods.fd_cancelling_final_time(
            lambda dt: methods.compile_model(case.beam, THESIS['grid_points'], dt, name),
            ANGLE, K_INDEX)
        residual = {}
        final_times = (('own', te_own), ('exact', case.final_time),
                       ('non', _non_cancelling_time(case)))
        for label, te in final_times:
            sol = methods.simulate(case.beam, rectangular_pulse(ANGLE / te, te), 1.1 * te, name,
                                   grid_points=THESIS['grid_points'],
                                   time_step=te / THESIS['steps_to_te'], residual_modes=1)
            residual[label] = sol.residual[0]
        rows.append((f'{name} FD first-mode residual / non-cancelling residual', '-',
                     f"{residual['own'] / residual['non']:.2e} with its own te* = {te_own:.1f}; "
                     f"{residual['exact'] / residual['non']:.2e} with the exact te*",
                     "own te from the grid's first frequency (N = 20); the exact te misses it "
                     "by the grid's frequency error"))
    return rows


def _convergence(case) -> str:
    """
    Measure the observed orders of the first natural frequency and of the RMS tip error.

    Thesis pulse, N and M refined together, M = 300 N.
    """
    profile = rectangular_pulse(case.rate, case.final_time)
    end = 1.2 * case.final_time
    grids = (10, 20, 40, 80)
    header = '| method | quantity | N = ' + ' | N = '.join(map(str, grids))
    lines = [header + ' | observed orders |',
             '|---|---|' + '---|' * len(grids) + '---|']
    exact_modes = ModalBeam.build(case.beam, 60)
    references = {}
    for name in ('thesis', 'fd-staggered', 'fd-ghost'):
        freq_err, tip_err = [], []
        for n in grids:
            steps = 300 * n
            model = methods.compile_model(case.beam, n, end / steps, name)
            freq_err.append(abs(methods.fd_modes(model, 1)[0][0] / exact_modes.frequency[0] - 1))
            sol = methods.simulate(case.beam, profile, end, name, grid_points=n,
                                   time_step=end / steps, residual_modes=1)
            if steps not in references:
                references[steps] = methods.exact_solution(
                    case.beam, profile, end, time_step=end / steps, n_modes=60).tip_deflection
            tip_err.append(methods.relative_error(sol.tip_deflection, references[steps])[1])
        for label, errs in (('first frequency, relative error', freq_err),
                            ('tip deflection, RMS error / peak', tip_err)):
            orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
            lines.append(f'| {name} | {label} | ' + ' | '.join(f'{e:.2e}' for e in errs)
                         + ' | ' + ', '.join(f'{o:.2f}' for o in orders) + ' |')
    return '\n'.join(lines) + '\n'


def _write_table(rows, md_path, csv_path):
    lines = ['| quantity | thesis | ours | note |', '|---|---|---|---|']
    lines += [f'| {a} | {b} | {c} | {d} |' for a, b, c, d in rows]
    md_path.write_text('\n'.join(lines) + '\n')
    with open(csv_path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['quantity', 'thesis', 'ours', 'note'])
        writer.writerows(rows)


def _plot(case, solutions, reference, out_dir):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []
    te = case.final_time
    series = solutions['series (8 terms)']

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(series.t, series.tip_deflection, lw=1)
    ax.axvline(te, color='grey', ls=':', lw=1)
    ax.set(title='Plot 1: tip deflection from the series (8 terms)', xlabel='t*',
           ylabel='nondimensional tip position v*(1)')
    paths.append(_save(fig, out_dir / 'plot1_tip_series.png'))

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(solutions['thesis'].t, solutions['thesis'].tip_deflection, lw=1,
            label='thesis scheme (N=20, M=5000)')
    ax.plot(solutions['fd-staggered'].t, solutions['fd-staggered'].tip_deflection, lw=1, ls='--',
            label='our scheme (N=20, M=5000)')
    ax.plot(reference.t, reference.tip_deflection, lw=0.8, color='k', alpha=0.5,
            label='exact (60 modes)')
    ax.axvline(te, color='grey', ls=':', lw=1)
    ax.legend(loc='lower left', fontsize=8)
    ax.set(title='Plot 2: tip deflection from the finite-difference scheme', xlabel='t*',
           ylabel='nondimensional tip position v*(1)')
    paths.append(_save(fig, out_dir / 'plot2_tip_fd.png'))

    thesis = solutions['thesis']
    fig, (top, zoom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax in (top, zoom):
        ax.plot(thesis.t, thesis.hub_torque * 1e6, lw=0.8,
                label='thesis scheme (one-step impulses)')
        ax.plot(series.t, series.hub_torque * 1e6, lw=0.8, color='k', alpha=0.6,
                label='series, 8 terms (between the impulses)')
        ax.axvline(te, color='grey', ls=':', lw=1)
    smooth = np.nanmax(np.abs(series.hub_torque[(series.t > 0.02 * te) & (series.t < 0.98 * te)]))
    zoom.set_ylim(-3 * smooth * 1e6, 3 * smooth * 1e6)
    top.legend(loc='upper right', fontsize=8)
    top.set(title='Plot 3: torque applied at the hub', ylabel='torque* x 1e6')
    zoom.set(xlabel='t*', ylabel='torque* x 1e6 (zoom)')
    paths.append(_save(fig, out_dir / 'plot3_hub_torque.png'))

    fig, ax = plt.subplots(figsize=(6, 4))
    x = np.linspace(0.0, 1.0, 801)
    ax.plot(x, case.beam.hub_radius + x, color='k', label='r0* + x*')
    for n in (4, 8, 32):
        ax.plot(x, ModalBeam.build(case.beam, n).body_force_series(x), lw=1, label=f'{n} terms')
    ax.legend(fontsize=8)
    ax.set(title='Plot 4: body force and its modal series', xlabel='x*',
           ylabel='sum a_n Phi_n(x*)')
    paths.append(_save(fig, out_dir / 'plot4_body_force.png'))
    return paths


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('out/thesis'), help='output folder')
    args = parser.parse_args(argv)
    run(args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
