"""
Accuracy against cost: python -m flexbeam_sim.tools.study [--out docs/study] [--quick].

    [--workers N | --scheduler ADDRESS]: where the runs execute (tools/executor.py).

Sweeps the grid size N and the time step dt for the simulation methods
("hermite": cubic Hermite elements stepped by 2-stage Gauss-Legendre, our
default; the finite-difference schemes "thesis", the published closure as
the thesis's program runs it, "fd-staggered", the published matrix read as
a staggered grid, and "fd-ghost", our ghost-node closure) and the number
of terms n of the modal solution, on two maneuvers of the thesis beam:

- "rectangular": the thesis's pulse through 90 degrees (te = 4.98 s,
  cancelling the first mode), observed to 1.2 te as the thesis's program;
- "smooth": the same pulse with half-cosine ramps of 0.05 s at both edges
  (same total angle, same te), observed for 8 s.

Each configuration is measured against the exact solution (the modal
series with many terms, evaluated at the same times): tip deflection
(largest and RMS error over the run, relative to the exact peak), first
natural frequency, first-mode residual after the maneuver, hub torque; and
its cost, the wall time of the `methods.simulate` call per simulated
second and the real-time factor.  Writes accuracy_cost.{md,csv,png}.
"""
from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from dataclasses import field
import math
from pathlib import Path
import shutil
import sys
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.tools import executor as executors
from flexbeam_sim.tools.thesis import ANGLE
from flexbeam_sim.tools.thesis import ThesisCase
import numpy as np

FD_NAMES = ('thesis', 'fd-staggered', 'fd-ghost', 'hermite')
# fourth-order elements reach the FD's accuracy on far fewer nodes
GRIDS = {'hermite': {'full': (5, 10, 20, 40), 'quick': (5, 10)}}
# Steps per te: dt = te / M.  The finest divides every coarser one, so the
# reference evaluated at te / max(M) contains every run's time points.
FULL = {'name': 'full', 'grids': (10, 20, 40, 80), 'steps_per_te': (1250, 2500, 5000, 10000),
        'modal_terms': {'rectangular': (2, 4, 8, 16), 'smooth': (2, 4, 8, 16)}}
QUICK = {'name': 'quick', 'grids': (10, 20, 40), 'steps_per_te': (1250,),
         'modal_terms': {'rectangular': (2, 4), 'smooth': (2,)}}
MODAL_STEPS_PER_TE = 2500     # output spacing of the modal runs (te/2500, 2 ms)
RECT_REFERENCE_TERMS = 60
SMOOTH_REFERENCE_TERMS = 24
RAMP_SECONDS = 0.05
SMOOTH_SECONDS = 8.0
GOAL_ERROR = 0.01
GOAL_RTF = 100.0


@dataclass
class Maneuver:
    name: str
    profile: object
    end_time: float           # nondimensional, a whole number of coarsest steps
    rate: float               # plateau rate (nondimensional)
    jumps: tuple              # instants of rate jumps (excluded from the torque error)
    reference: object = None  # reference arrays on the finest grid
    ref_steps_per_te: int = 0


@dataclass
class Reference:
    t: np.ndarray
    tip: np.ndarray
    torque: np.ndarray
    residual1: float
    wall: float
    terms: int


@dataclass
class Row:
    maneuver: str
    method: str
    grid_points: int | None
    modal_terms: int | None
    steps_per_te: int
    dt_ms: float
    tip_max: float
    tip_rms: float
    freq_space: float
    freq_spacetime: float
    residual_error: float
    torque_rms: float
    wall: float
    simulated_s: float
    pareto: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def wall_per_s(self) -> float:
        return self.wall / self.simulated_s

    @property
    def rtf(self) -> float:
        return self.simulated_s / self.wall

    @property
    def label(self) -> str:
        if self.method == 'modal':
            return f'modal n={self.modal_terms}'
        return f'{self.method} N={self.grid_points} dt=te/{self.steps_per_te}'


def build_maneuvers(case, finest: int, log) -> list[Maneuver]:
    te, ts = case.final_time, case.time_scale
    coarse = te / 1250.0
    rect = Maneuver('rectangular', rectangular_pulse(case.rate, te), 1.2 * te, case.rate,
                    (0.0, te))
    smooth_end = round(SMOOTH_SECONDS / ts / coarse) * coarse
    smooth_profile = SmoothedPulse(ANGLE, te, RAMP_SECONDS / ts)
    smooth = Maneuver('smooth', smooth_profile, smooth_end, smooth_profile.rate, ())
    for m in (rect, smooth):
        start = time.perf_counter()
        # the modal solution propagates steady stretches in closed form and
        # integrates only the ramps, so many terms stay cheap
        terms = RECT_REFERENCE_TERMS if m.name == 'rectangular' else SMOOTH_REFERENCE_TERMS
        sol = methods.exact_solution(case.beam, m.profile, m.end_time, time_step=te / finest,
                                     n_modes=terms, residual_modes=1)
        ref = Reference(sol.t, sol.tip_deflection, sol.hub_torque, float(sol.residual[0]), 0.0,
                        terms)
        ref.wall = time.perf_counter() - start
        m.reference, m.ref_steps_per_te = ref, finest
        log(f'reference {m.name}: {ref.terms} modes, {len(ref.t)} times, {ref.wall:.1f} s wall')
    return [rect, smooth]


# -- measuring one configuration -------------------------------------------------
def _reference_at(m: Maneuver, steps_per_te: int, count: int):
    stride = m.ref_steps_per_te // steps_per_te
    if stride * steps_per_te != m.ref_steps_per_te:
        raise ValueError(f'te/{steps_per_te} is not a multiple of the reference spacing')
    ref = m.reference
    sl = slice(0, (count - 1) * stride + 1, stride)
    return ref.t[sl], ref.tip[sl], ref.torque[sl]


def torque_error(m: Maneuver, t, torque, ref_torque, dt) -> float:
    """
    Return the RMS torque error relative to the exact peak.

    Only the samples more than two steps away from a rate jump count (the
    one-step impulses of a rectangular pulse and their neighbours are left
    out); NaNs (the last level) are left out too.
    """
    keep = np.isfinite(torque) & np.isfinite(ref_torque)
    for tj in m.jumps:
        keep &= np.abs(t - tj) > 2.0 * dt + 1e-9 * dt
    diff = torque[keep] - ref_torque[keep]
    return float(math.sqrt(np.mean(diff ** 2)) / np.max(np.abs(ref_torque[keep])))


def measure(case, m: Maneuver, method: str, *, grid_points=None, modal_terms=None,
            steps_per_te: int) -> Row:
    te, ts = case.final_time, case.time_scale
    dt = te / steps_per_te
    w1 = case.modes.frequency[0]
    start = time.perf_counter()
    if method == 'modal':
        sol = methods.exact_solution(case.beam, m.profile, m.end_time, time_step=dt,
                                     n_modes=modal_terms, residual_modes=1)
    else:
        sol = methods.simulate(case.beam, m.profile, m.end_time, method, grid_points=grid_points,
                               time_step=dt, residual_modes=1)
    wall = time.perf_counter() - start
    t_ref, tip_ref, torque_ref = _reference_at(m, steps_per_te, len(sol.t))
    if len(t_ref) != len(sol.t) or np.max(np.abs(t_ref - sol.t)) > 1e-6 * dt:
        raise RuntimeError('reference and solution times do not match')
    tip_max, tip_rms = methods.relative_error(sol.tip_deflection, tip_ref)
    if method == 'modal':
        freq_space = freq_spacetime = 0.0
    else:
        w_grid = float(sol.model.natural_frequencies(1)[0])
        freq_space = w_grid / w1 - 1.0
        freq_spacetime = sol.model.step_frequency(1) / w1 - 1.0
    scale = 2.0 * case.modes.load[0] * m.rate / w1      # the non-cancelling residual
    residual_error = abs(float(sol.residual[0]) - m.reference.residual1) / scale
    return Row(m.name, method, grid_points, modal_terms, steps_per_te, dt * ts * 1e3,
               tip_max, tip_rms, freq_space, freq_spacetime, residual_error,
               torque_error(m, sol.t, sol.hub_torque, torque_ref, dt), wall, m.end_time * ts)


# -- the sweep -------------------------------------------------------------------
def _measure_task(task) -> Row:
    case, m, name, kw = task
    return measure(case, m, name, **kw)


def sweep(case, plan: dict, log, executor=None) -> tuple[list[Row], list[Maneuver]]:
    finest = max(plan['steps_per_te'] + (MODAL_STEPS_PER_TE,))
    maneuvers = build_maneuvers(case, finest, log)
    cases = []
    for m in maneuvers:
        for name in FD_NAMES:
            grids = GRIDS.get(name, {}).get(plan.get('name', 'full'), plan['grids'])
            for n in grids:
                for steps in plan['steps_per_te']:
                    cases.append((m, name, {'grid_points': n, 'steps_per_te': steps}))
        for terms in plan['modal_terms'][m.name]:
            cases.append((m, 'modal', {'modal_terms': terms,
                                       'steps_per_te': MODAL_STEPS_PER_TE}))
    executor = executor or executors.LocalPool()
    log(f'{len(cases)} runs on {executor.describe()}')

    def progress(done, total):
        log(f'[{done:3d}/{total}] runs done')

    rows = executor.map(_measure_task, [(case, m, name, kw) for m, name, kw in cases], progress)
    for row in rows:
        log(f'{row.maneuver:11s} {row.label:28s} tip rms {row.tip_rms:8.2e}  '
            f'max {row.tip_max:8.2e}  {row.rtf:8.1f}x real time')
    for name in ('rectangular', 'smooth'):
        mark_pareto([r for r in rows if r.maneuver == name])
    return rows, maneuvers


def mark_pareto(rows: list[Row]) -> None:
    """Pareto-optimal in (wall time per simulated second, RMS tip error)."""
    best = math.inf
    for r in sorted(rows, key=lambda r: (r.wall_per_s, r.tip_rms)):
        r.pareto = r.tip_rms < best
        best = min(best, r.tip_rms)


def goal_lines(rows: list[Row]) -> list[str]:
    lines = []
    for maneuver in ('rectangular', 'smooth'):
        for method in (*FD_NAMES, 'modal'):
            ok = [r for r in rows if r.maneuver == maneuver and r.method == method
                  and r.tip_rms <= GOAL_ERROR]
            if not ok:
                best = min((r for r in rows if r.maneuver == maneuver and r.method == method),
                           key=lambda r: r.tip_rms, default=None)
                tail = (f'; best RMS {best.tip_rms:.2%} ({best.label}, {best.rtf:.0f}x)'
                        if best else '')
                lines.append(f'{maneuver:11s} {method:9s}: no configuration within 1 % RMS{tail}')
                continue
            r = max(ok, key=lambda r: r.rtf)
            verdict = 'meets' if r.rtf >= GOAL_RTF else 'misses'
            lines.append(f'{maneuver:11s} {method:9s}: {r.label} gives {r.tip_rms:.2%} RMS '
                         f'({r.tip_max:.2%} max) at {r.rtf:.0f}x real time -> '
                         f'{verdict} 1 % at 100x')
    return lines


# -- outputs ---------------------------------------------------------------------
CSV_FIELDS = ('maneuver', 'method', 'grid_points', 'modal_terms', 'steps_per_te', 'dt_ms',
              'tip_max_rel', 'tip_rms_rel', 'f1_rel_error_space', 'f1_rel_error_space_time',
              'residual1_error_rel', 'torque_rms_rel', 'wall_s', 'simulated_s',
              'wall_s_per_simulated_s', 'real_time_factor', 'pareto')


def write_csv(rows, path: Path) -> None:
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(CSV_FIELDS)
        for r in rows:
            w.writerow([r.maneuver, r.method, r.grid_points or '', r.modal_terms or '',
                        r.steps_per_te, f'{r.dt_ms:.4f}', f'{r.tip_max:.4e}', f'{r.tip_rms:.4e}',
                        f'{r.freq_space:.4e}', f'{r.freq_spacetime:.4e}',
                        f'{r.residual_error:.4e}', f'{r.torque_rms:.4e}',
                        f'{r.wall:.4f}', f'{r.simulated_s:.4f}', f'{r.wall_per_s:.4e}',
                        f'{r.rtf:.2f}', int(r.pareto)])


def write_markdown(case, rows, maneuvers_info, goals, path: Path, plan_name: str) -> None:
    te_s = case.final_time * case.time_scale
    out = ['# Accuracy against cost', '',
           f'Generated by `python -m flexbeam_sim.tools.study` ({plan_name} sweep). '
           'Thesis beam, '
           f'f1 = {case.modes.frequency[0] / case.time_scale / (2 * math.pi):.4f} Hz, '
           f'te = {te_s:.4f} s, 90 degrees.', '',
           '## How to read', '',
           'Each row is one run of `methods.simulate` compared with the exact solution at the '
           'same times. *Exact* is the modal series: '
           f'{RECT_REFERENCE_TERMS} terms in closed form for the rectangular pulse, '
           f'{SMOOTH_REFERENCE_TERMS} terms for the smooth pulse (ramps integrated with DOP853 at '
           'rtol 1e-10, plateau and rest propagated in closed form, by `modal.integrate`). '
           '**tip max / tip RMS**: largest and RMS difference of the tip deflection over the '
           "whole run, relative to the exact peak. **f1 (space)**: relative error of the grid's "
           'first natural frequency (generalised eigenproblem of the discrete beam); '
           '**f1 (space+time)**: '
           "the frequency at which the time scheme rings that mode at this dt (the model's "
           '`step_frequency`: for FD '
           'cos(W dt) = (1 - (1/2 - beta) w^2 dt^2) / (1 + beta w^2 dt^2), '
           'for the Gauss-Legendre steps 2 atan((w dt/2) / (1 - (w dt)^2/12)) / dt); the modal '
           'solution has exact frequencies (0). **residual**: |A1 - A1_exact| of the first-mode '
           'amplitude '
           "sqrt(q^2 + (q'/w1)^2) at the end of the run (hub at rest), divided by the residual a "
           "non-cancelling pulse would leave, 2 a1 rate / w1 (the rectangular pulse's te cancels "
           'the first mode exactly, so there A1_exact = 0). **torque RMS**: RMS hub-torque '
           'difference relative to the exact peak, leaving out the samples within two steps of a '
           "rate jump (the rectangular pulse's one-step impulses at t = 0 and te) and the last "
           "level (undefined); the modal runs' torque is the smooth part. On the rectangular "
           'pulse the torque reference itself is not converged (the modal torque series '
           'converges slowly after a rate jump: 16 terms still differ from 60 by about 10 % '
           'RMS), so those torque errors are dominated by the reference and read only as an '
           "upper bound; the smooth pulse's torque errors are meaningful. **cost**: wall time of "
           'the `simulate` call (compile, stepping, outputs, residual projection; one run, '
           'perf_counter, a shared 2-core machine, so +-30 %) per simulated second, and the '
           'real-time factor RTF = simulated s / wall s. FD runs step at dt = te/M; modal runs '
           f'are evaluated at te/{MODAL_STEPS_PER_TE} (cost of the modal method on the smooth '
           'pulse is its adaptive ODE integrator, limited to a quarter period of its highest '
           'mode). '
           '**P** marks the Pareto-optimal configurations in (wall time per simulated s, RMS tip '
           'error): nothing is both cheaper and more accurate.', '']
    out += ['## The goal: 1 % RMS tip error at 100x real time', '',
            'Best real-time factor among configurations within 1 % RMS tip error:', '', '```']
    out += goals + ['```', '']
    for m in maneuvers_info:
        sub = [r for r in rows if r.maneuver == m.name]
        front = sorted((r for r in sub if r.pareto), key=lambda r: r.wall_per_s)
        out += [f'## {m.name} pulse ({m.end_time * case.time_scale:.3f} s simulated; reference '
                f'{m.reference.terms} modes, {m.reference.wall:.1f} s wall)', '',
                'Pareto front (cheapest first): ' + '; '.join(
                    f'{r.label} ({r.tip_rms:.2%}, {r.rtf:.0f}x)' for r in front), '',
                '| method | N / n | dt (ms) | tip max | tip RMS | f1 (space) | f1 (space+time) | '
                'residual | torque RMS | wall ms / sim s | RTF | P |',
                '|---|---|---|---|---|---|---|---|---|---|---|---|']
        for r in sub:
            size = f'n={r.modal_terms}' if r.method == 'modal' else f'N={r.grid_points}'
            out.append(f'| {r.method} | {size} | {r.dt_ms:.3f} | {r.tip_max:.2e} | '
                       f'{r.tip_rms:.2e} | '
                       f'{r.freq_space:+.2e} | {r.freq_spacetime:+.2e} | {r.residual_error:.2e} | '
                       f'{r.torque_rms:.2e} | {r.wall_per_s * 1e3:.1f} | {r.rtf:.1f} | '
                       f"{'P' if r.pareto else ''} |")
        out.append('')
    path.write_text('\n'.join(out))


def plot(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    style = {'thesis': ('o', 'tab:red'), 'fd-staggered': ('s', 'tab:blue'),
             'fd-ghost': ('^', 'tab:green'), 'hermite': ('P', 'tab:orange'),
             'modal': ('D', 'tab:purple')}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    floor = 1e-9
    for ax, name in zip(axes, ('rectangular', 'smooth')):
        sub = [r for r in rows if r.maneuver == name]
        for method, (marker, colour) in style.items():
            pts = [r for r in sub if r.method == method]
            if pts:
                ax.scatter([r.rtf for r in pts], [max(r.tip_rms, floor) for r in pts],
                           marker=marker, color=colour, label=method, alpha=0.8, s=28)
        front = sorted((r for r in sub if r.pareto), key=lambda r: -r.rtf)
        if front:
            xs, ys = [], []
            for r in front:      # staircase: from the fastest to the most accurate
                if xs:
                    xs.append(r.rtf), ys.append(ys[-1])
                xs.append(r.rtf), ys.append(max(r.tip_rms, floor))
            ax.plot(xs, ys, color='k', lw=1, ls='--', label='Pareto front', zorder=0)
        ax.axhline(GOAL_ERROR, color='grey', lw=0.8, ls=':')
        ax.axvline(GOAL_RTF, color='grey', lw=0.8, ls=':')
        ax.scatter([GOAL_RTF], [GOAL_ERROR], marker='*', s=150, color='gold', edgecolor='k',
                   zorder=5, label='goal: 1 % at 100x')
        ax.set(xscale='log', yscale='log', xlabel='real-time factor (simulated s / wall s)',
               title=f'{name} pulse')
        ax.grid(True, which='both', alpha=0.25)
    axes[0].set_ylabel('RMS tip-deflection error / exact peak')
    axes[1].legend(fontsize=8, loc='lower left')
    fig.suptitle('flexbeam_sim: accuracy against cost (right and down is better)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out_dir: Path, plan: dict | None = None, plan_name: str = 'full', log=None,
        executor=None) -> list[Row]:
    if log is None:
        def log(msg):
            print(msg, file=sys.stderr, flush=True)
    plan = plan or FULL
    out_dir.mkdir(parents=True, exist_ok=True)
    case = ThesisCase.build()
    started = time.perf_counter()
    rows, info = sweep(case, plan, log, executor)
    goals = goal_lines(rows)
    write_csv(rows, out_dir / 'accuracy_cost.csv')
    write_markdown(case, rows, info, goals, out_dir / 'accuracy_cost.md', plan_name)
    plot(rows, out_dir / 'accuracy_cost.png')
    print('1 % RMS tip error at 100x real time, best real-time factor per method:')
    for line in goals:
        print('  ' + line)
    for suffix in ('md', 'csv', 'png'):
        print(f"wrote {out_dir / ('accuracy_cost.' + suffix)}")
    log(f'study took {time.perf_counter() - started:.1f} s')
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('docs/study'), help='output folder')
    parser.add_argument('--quick', action='store_true', help='a tiny sweep (seconds), for tests')
    parser.add_argument('--cost-model', type=Path, default=None,
                        help="also install the table as the simulator's cost model "
                             '(config/accuracy_cost.csv, read by its accuracy_target)')
    executors.add_arguments(parser)
    args = parser.parse_args(argv)
    executor = executors.make_executor(args.workers, args.scheduler)
    try:
        run(args.out, QUICK if args.quick else FULL, 'quick' if args.quick else 'full',
            executor=executor)
    finally:
        if hasattr(executor, 'close'):
            executor.close()
    if args.cost_model:
        shutil.copyfile(args.out / 'accuracy_cost.csv', args.cost_model)
        print(f'wrote {args.cost_model}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
