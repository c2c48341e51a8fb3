"""
Accuracy against cost: python -m flexbeam_sim.tools.study [--plan full|reduced|quick].

    [--out docs/study] [--no-tables]

    [--workers N | --scheduler ADDRESS]: where the runs execute (tools/executor.py).

Every variant of VARIANTS (a simulation method with the scene effects it
runs with; the exact modal solution too) on a ladder of grids and time
steps, on the maneuvers of the thesis beam in planning.model_form: the
thesis's rectangular pulse, the smooth pulse (half-cosine ramps of 0.05 s)
and the same turn in 4/6 of the time, the tip near the 10 % validity limit.

Two errors per run, the largest and RMS tip difference relative to the
reference's peak: against the exact solution of the linear model the run
simulates (the modal series for simple flexure; with centrifugal
stiffening a converged Hermite run, its convergence printed), and against
a geometrically exact beam (converged Exudyn ANCF, the traces in
docs/study/exact_reference.npz made by benchmarks.exact_reference), where
the linear model's own error is the floor.

Two costs per run, wall time per simulated second: the bare model
(`methods.simulate`), and the node as a ROS user runs it: the same method,
grid and step in `flexbeam_sim.Simulator` (what the node runs) ticked
free-running as the node ticks it, outputs at 100 Hz with /clock wanted
(a /clock subscriber), the maneuver's plateau rate held
(benchmarks.node_cost measures the node itself beside it).

Writes accuracy_cost.{md,csv,png}, and the two tables the node reads:
config/step_cost.csv (the accuracy target's cost of a step, from operation
counts: planning/step_cost.py) and config/model_form.csv (the linear
model's own error against the geometrically exact beam, per amplitude:
planning/model_form.py).  A method or effect added later is one more row
of VARIANTS (and of EFFECTS).
"""
from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
import math
import os
from pathlib import Path
import sys
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.paths import config_dir
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import accuracy
from flexbeam_sim.planning import model_form
from flexbeam_sim.planning import step_cost
from flexbeam_sim.tools import executor as executors
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
EXACT_REFERENCE = ROOT / 'docs' / 'study' / 'exact_reference.npz'


@dataclass(frozen=True)
class Variant:
    """A row family of the study: a method and the scene effects it runs with."""

    label: str
    method: str           # a methods.METHODS name, or 'modal' (the exact series)
    effects: str          # a key of EFFECTS
    family: str           # which grid ladder of a plan: 'fd', 'hermite' or 'modal'


# each effect set: the effects, the scene the node runs it in, the linear reference
EFFECTS = {
    'simple flexure': (SIMPLE_FLEXURE, 'scenes/thesis.yaml', 'modal series'),
    'stiffened': (Effects(centrifugal_stiffening=True), 'scenes/fast_spin.yaml',
                  'converged hermite'),
    # the geometrically exact beam's own exact solution is the exact reference itself
    'large deflection': (Effects(centrifugal_stiffening=True, large_deflection=True),
                         'scenes/large_deflection.yaml', 'geometrically exact'),
}
VARIANTS = (
    Variant('thesis', 'thesis', 'simple flexure', 'fd'),
    Variant('fd-staggered', 'fd-staggered', 'simple flexure', 'fd'),
    Variant('fd-ghost', 'fd-ghost', 'simple flexure', 'fd'),
    Variant('hermite', 'hermite', 'simple flexure', 'hermite'),
    Variant('hermite-exact', 'hermite-exact', 'simple flexure', 'hermite'),
    Variant('modal', 'modal', 'simple flexure', 'modal'),
    Variant('fd-staggered+stiffening', 'fd-staggered', 'stiffened', 'fd'),
    Variant('hermite+stiffening', 'hermite', 'stiffened', 'hermite'),
    Variant('hermite-exact+stiffening', 'hermite-exact', 'stiffened', 'hermite'),
    Variant('hermite+large deflection', 'hermite', 'large deflection', 'large'),
)
SWEPT = ('rectangular', 'smooth', 'fast')
PLANS = {
    'full': {'fd': (10, 20, 40, 80), 'hermite': (5, 8, 12, 20, 40), 'modal': (2, 4, 8, 16),
             'large': (8, 12, 20), 'steps_ms': (8.0, 4.0, 2.0, 1.0, 0.5),
             'large_steps_ms': (4.0, 1.0), 'maneuvers': SWEPT, 'node_seconds': 8.0},
    'reduced': {'fd': (20, 40), 'hermite': (8, 12, 20), 'modal': (4, 8), 'large': (8, 20),
                'steps_ms': (8.0, 4.0, 1.0), 'large_steps_ms': (4.0,), 'maneuvers': SWEPT,
                'node_seconds': 8.0},
    # for the tests: a coarser stiffened reference, a second of the node
    'quick': {'fd': (10,), 'hermite': (5, 10), 'modal': (2,), 'large': (5,),
              'steps_ms': (4.0,), 'large_steps_ms': (4.0,), 'maneuvers': ('smooth',),
              'node_seconds': 1.0, 'converged': ('hermite', 20, 14, 0.5), 'repeats': 1},
}
MODAL_STEP_MS = 2.0
SERIES_TERMS = {'rectangular': 60}       # the modal reference's terms (else DEFAULT_TERMS)
DEFAULT_TERMS = 24
CONVERGED = ('hermite', 40, 28, 0.125)   # the stiffened reference: method, N, check N, dt ms
# where no peer trace is stored (the rectangular pulse's Exudyn ladder was stopped for
# time: docs/study/exact_reference.md), the
# geometrically exact reference is the large-deflection model, N and check N at the plan's
# finest step
EXACT_CONVERGED = (40, 20)
NODE_RATE = 100.0                        # Hz, outputs and commands of the node runs
TARGET = (1e-4, 1000.0)                  # the smooth pulse's front: largest tip error, RTF
# a bare run's cost is the best of this many rounds of the whole sweep (the same
# arithmetic each time, so the same errors), so that a slow spell of a shared machine,
# which may last seconds, does not move a point off the front; the large-deflection
# model, seconds a run, is run in the first round only
REPEATS = 3


@dataclass
class Reference:
    """A maneuver's references on the finest step of the plan (SI tip, m)."""

    name: str
    maneuver: object            # model_form.ReferenceManeuver
    step_ms: float
    t: np.ndarray               # s
    linear: dict                # effects key -> tip
    linear_note: dict           # effects key -> how it was made and how converged
    exact: np.ndarray           # the geometrically exact tip at t
    exact_note: str             # how it was made
    peak: float                 # m, of the geometrically exact tip


@dataclass
class Row:
    maneuver: str
    variant: str
    method: str
    effects: str
    size: int                   # N, or the modal terms
    dt_ms: float
    tip_max: float
    tip_rms: float
    exact_max: float
    exact_rms: float
    bare: float                 # wall s of the stepping per simulated s (after the build)
    bare_cpu: float             # CPU s of the process per simulated s (less load-dependent)
    build: float                # wall s of the model's build (NaN: modal, in `bare`)
    node: float = math.nan      # wall s per simulated s in the Simulator at 100 Hz
    counted: float = math.nan   # s per simulated s by config/step_cost.csv
    pareto: bool = False

    @property
    def label(self) -> str:
        kind = 'n' if self.method == 'modal' else 'N'
        return f'{self.variant} {kind}={self.size} dt={self.dt_ms:g} ms'


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def load_text() -> str:
    """Give the machine's load average (1, 5, 15 min) and cores, as a sentence."""
    one, five, fifteen = os.getloadavg()
    return f'load average {one:.2f} / {five:.2f} / {fifteen:.2f} on {os.cpu_count()} cores'


# -- references -----------------------------------------------------------------------
def exact_traces(path: Path = EXACT_REFERENCE) -> dict:
    """Give {maneuver: (t, tip)} of the geometrically exact reference file (empty if none)."""
    if not path.exists():
        return {}
    with np.load(path) as data:
        t = data['t']
        return {k.split('|', 1)[1]: (t[: len(data[k])], data[k]) for k in data.files
                if k.startswith('tip|')}


def _times(maneuver, step_ms: float) -> tuple[float, int]:
    """Give the end (s) on the step grid and the number of steps."""
    count = int(round(maneuver.end / (step_ms * 1e-3)))
    return count * step_ms * 1e-3, count


def _at(t, trace_t, trace):
    from scipy.interpolate import CubicSpline
    return CubicSpline(trace_t, trace)(np.clip(t, trace_t[0], trace_t[-1]))


_LINEAR = {}     # (maneuver, effects, step ms) -> linear_reference's answer, made once


def linear_reference(beam_si, maneuver, effects_key: str, step_ms: float, name: str,
                     converged=CONVERGED):
    """Give (t, tip m, note) of the linear model's exact (or converged) solution."""
    key = (name, effects_key, step_ms, converged)
    if key not in _LINEAR:
        _LINEAR[key] = _linear_reference(beam_si, maneuver, effects_key, step_ms, name,
                                         converged)
    return _LINEAR[key]


def _linear_reference(beam_si, maneuver, effects_key, step_ms, name, converged):
    beam = beam_si.nondimensional()
    ts = beam_si.time_scale
    end, _ = _times(maneuver, step_ms)
    profile = maneuver.profile(ts)
    if EFFECTS[effects_key][2] == 'modal series':
        terms = SERIES_TERMS.get(name, DEFAULT_TERMS)
        sol = methods.exact_solution(beam, profile, end / ts, time_step=step_ms * 1e-3 / ts,
                                     n_modes=terms, residual_modes=1)
        return sol.t * ts, sol.tip_deflection * beam_si.length, f'modal series, {terms} terms'
    method, n, check, fine_ms = converged
    stride = int(round(step_ms / fine_ms))
    effects = EFFECTS[effects_key][0]
    tips = []
    for grid in (n, check):
        sol = methods.simulate(beam, profile, end / ts, method, grid_points=grid,
                               time_step=fine_ms * 1e-3 / ts, residual_modes=1, effects=effects)
        tips.append(sol.tip_deflection[::stride] * beam_si.length)
    t = sol.t[::stride] * ts
    gap = float(np.max(np.abs(tips[0] - tips[1])) / np.max(np.abs(tips[0])))
    return t, tips[0], (f'{method} N = {n}, dt = {fine_ms:g} ms (differs from N = {check} by '
                        f'{gap:.1e} of the peak)')


def build_references(beam_si, plan: dict, log) -> dict:
    finest = min(plan['steps_ms'] + (MODAL_STEP_MS,))
    traces = exact_traces()
    wanted = {v.effects for v in VARIANTS if plan.get(v.family)}
    refs = {}
    for name in plan['maneuvers']:
        m = model_form.REFERENCE_MANEUVERS[name]
        start = time.perf_counter()
        linear, notes, t = {}, {}, None
        for key in sorted(wanted):
            if EFFECTS[key][2] != 'geometrically exact':
                t, linear[key], notes[key] = linear_reference(
                    beam_si, m, key, finest, name, plan.get('converged', CONVERGED))
        if name in traces:
            exact, exact_note = _at(t, *traces[name]), 'converged Exudyn ANCF'
        else:
            exact, exact_note = large_deflection_reference(beam_si, m, finest, t)
        for key in wanted - set(linear):
            linear[key], notes[key] = exact, 'the geometrically exact reference'
        peak = float(np.max(np.abs(exact)))
        refs[name] = Reference(name, m, finest, t, linear, notes, exact, exact_note, peak)
        log(f'references {name}: {"; ".join(notes.values())}; geometrically exact: '
            f'{exact_note} ({time.perf_counter() - start:.1f} s)')
    return refs


def large_deflection_reference(beam_si, maneuver, step_ms: float, t) -> tuple:
    """Give (tip m at t, note) of the large-deflection model on EXACT_CONVERGED's grids."""
    beam, ts = beam_si.nondimensional(), beam_si.time_scale
    end, _ = _times(maneuver, step_ms)
    tips = []
    for grid in EXACT_CONVERGED:
        sol = methods.simulate(beam, maneuver.profile(ts), end / ts, 'hermite',
                               grid_points=grid, time_step=step_ms * 1e-3 / ts,
                               residual_modes=1, effects=EFFECTS['large deflection'][0])
        tips.append(sol.tip_deflection * beam_si.length)
    if len(tips[0]) != len(t):
        raise RuntimeError('the large-deflection reference and the linear one do not match')
    gap = float(np.max(np.abs(tips[0] - tips[1])) / np.max(np.abs(tips[0])))
    n, check = EXACT_CONVERGED
    return tips[0], (f'the large-deflection model, hermite N = {n}, dt = {step_ms:g} ms '
                     f'(differs from N = {check} by {gap:.1e} of the peak)')


def model_form_rows(beam_si, log) -> list[dict]:
    """Give the linear (stiffened) model's gap to the geometrically exact beam, per maneuver."""
    rows = []
    for name, (trace_t, trace) in exact_traces().items():
        m = model_form.REFERENCE_MANEUVERS[name]
        t, tip, note = linear_reference(beam_si, m, 'stiffened', 1.0, name)
        exact = _at(t, trace_t, trace)
        peak = float(np.max(np.abs(exact)))
        diff = tip - exact
        rows.append({'maneuver': name, 'amplitude': f'{peak / beam_si.length:.5f}',
                     'gap_max': f'{np.max(np.abs(diff)) / peak:.3e}',
                     'gap_rms': f'{np.sqrt(np.mean(diff ** 2)) / peak:.3e}', 'linear': note})
        log(f'model form {name}: peak {peak * 1e3:.2f} mm ({peak / beam_si.length:.2%} of L), '
            f"gap {float(rows[-1]['gap_max']):.3%} max")
    return sorted(rows, key=lambda r: float(r['amplitude']))


# -- one run ----------------------------------------------------------------------------
def measure(beam_si, ref: Reference, variant: Variant, size: int, step_ms: float) -> Row:
    beam, ts = beam_si.nondimensional(), beam_si.time_scale
    m = ref.maneuver
    end, count = _times(m, step_ms)
    profile = m.profile(ts)
    start, cpu = time.perf_counter(), time.process_time()
    build = math.nan
    if variant.method == 'modal':
        tip_nd = methods.exact_solution(beam, profile, end / ts, time_step=step_ms * 1e-3 / ts,
                                        n_modes=size, residual_modes=1).tip_deflection
    else:
        # methods.simulate's two parts, timed apart: a node builds once and then steps
        model = methods.compile_model(beam, size, step_ms * 1e-3 / ts, variant.method,
                                      EFFECTS[variant.effects][0])
        built, built_cpu = time.perf_counter(), time.process_time()
        build, start, cpu = built - start, built, built_cpu
        tip_nd = drive_profile(model, profile, count).tip
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    stride = int(round(step_ms / ref.step_ms))
    keep = slice(0, count * stride + 1, stride)
    linear = ref.linear[variant.effects][keep]
    if len(linear) != len(tip_nd):
        raise RuntimeError(f'{variant.label}: reference and run times do not match')
    tip = tip_nd * beam_si.length
    tip_max, tip_rms = methods.relative_error(tip, linear)
    diff = tip - ref.exact[keep]
    exact_max = float(np.max(np.abs(diff)) / ref.peak)
    exact_rms = float(np.sqrt(np.mean(diff ** 2)) / ref.peak)
    return Row(ref.name, variant.label, variant.method, variant.effects, size, step_ms,
               tip_max, tip_rms, exact_max, exact_rms, wall / end, cpu / end, build)


def node_cost(maneuver, variant: Variant, size: int, step_ms: float, seconds: float) -> float:
    """Give wall s per simulated s of the Simulator ticked as the node ticks it, at NODE_RATE."""
    return ticked_cost(EFFECTS[variant.effects][1], variant.method, size, step_ms * 1e-3,
                       maneuver.angle / maneuver.final_time, min(seconds, maneuver.end))


def ticked_cost(scene: str, method: str, size: int, dt: float, rate: float,
                seconds: float) -> float:
    """
    Give wall s per simulated s of `flexbeam_sim.Simulator` run as the node runs it.

    Free-running (real_time_factor 0), its timer's `tick` in a loop, outputs
    at NODE_RATE with /clock the one wanted (a /clock subscriber: the node
    builds only what is subscribed), a velocity command of `rate` rad/s held
    (benchmarks.node_cost measures the node beside it).
    """
    from flexbeam_sim import Simulator
    sim = Simulator(scene=scene, method=method, grid_points=size, time_step=dt,
                    publish_rate=NODE_RATE, real_time_factor=0.0, stop_time=seconds)
    sim.sinks.append(lambda output, ns, values: None)
    sim.wanted = lambda name: name == '/clock'
    sim.reset()
    sim.command('velocity', rate)
    start = time.perf_counter()
    while sim.engine.time < seconds - 0.5 * dt:
        sim.tick()
    return (time.perf_counter() - start) / sim.engine.time


# -- the sweep --------------------------------------------------------------------------
def _task(task):
    kind, beam_si, ref, variant, size, step_ms, seconds = task
    if kind == 'node':
        return node_cost(ref.maneuver, variant, size, step_ms, seconds)
    return measure(beam_si, ref, variant, size, step_ms)


def runs(plan: dict) -> list:
    """Give the (maneuver, variant, size, step) of every run of the plan."""
    out = []
    for name in plan['maneuvers']:
        for v in VARIANTS:
            steps = (MODAL_STEP_MS,) if v.method == 'modal' else \
                plan.get(f'{v.family}_steps_ms', plan['steps_ms'])
            for size in plan.get(v.family, ()):
                for step_ms in steps:
                    out.append((name, v, size, step_ms))
    return out


def sweep(beam_si, plan: dict, log, executor=None) -> tuple[list[Row], dict]:
    refs = build_references(beam_si, plan, log)
    todo = runs(plan)
    executor = executor or executors.LocalPool()
    log(f'{len(todo)} runs on {executor.describe()}')

    def progress(done, total):
        log(f'[{done:3d}/{total}] runs done')

    repeats = plan.get('repeats', REPEATS)
    rows = _best_of_rounds(executor, [('bare', beam_si, refs[n], v, s, d, 0.0)
                                      for n, v, s, d in todo], repeats, _fastest, log, progress)
    # the node's cost on the smooth pulse (the maneuver changes it little), one per model
    node_maneuver = 'smooth' if 'smooth' in refs else next(iter(refs))
    models = sorted({(v, s, d) for _, v, s, d in todo if v.method != 'modal'},
                    key=lambda k: (k[0].label, k[1], -k[2]))
    log(f'{len(models)} node runs (flexbeam_sim.Simulator, outputs at {NODE_RATE:g} Hz)')
    costs = _best_of_rounds(executor, [('node', beam_si, refs[node_maneuver], v, s, d,
                                        plan['node_seconds']) for v, s, d in models],
                            repeats, min, log, progress)
    node = {(v.label, s, d): c for (v, s, d), c in zip(models, costs)}
    table = step_cost.read(config_dir() / step_cost.TABLE) \
        if (config_dir() / step_cost.TABLE).exists() else {}
    for r in rows:
        r.node = node.get((r.variant, r.size, r.dt_ms), math.nan)
        drive_key = (r.method, r.size, r.dt_ms, 'velocity')
        if drive_key in table:
            r.counted = table[drive_key] / (r.dt_ms * 1e-3)
        log(f'{r.maneuver:11s} {r.label:40s} tip max {r.tip_max:8.2e}  vs exact beam '
            f'{r.exact_max:8.2e}  {1 / r.bare:8.0f}x bare, {1 / r.node:6.0f}x node')
    for name in plan['maneuvers']:
        mark_pareto([r for r in rows if r.maneuver == name])
    return rows, refs


def _best_of_rounds(executor, tasks: list, repeats: int, best, log, progress) -> list:
    """
    Run the `_task`s, then again in later rounds, keeping best(kept, new) of each.

    The large-deflection model, seconds a run, is run in the first round only.
    """
    results = executor.map(_task, tasks, progress)
    again = [i for i, task in enumerate(tasks) if task[3].effects != 'large deflection']
    for round_ in range(2, repeats + 1):
        log(f'round {round_} of {repeats}: {len(again)} {tasks[0][0]} runs again, '
            'the best time kept')
        for i, result in zip(again, executor.map(_task, [tasks[i] for i in again], progress)):
            results[i] = best(results[i], result)
    return results


def _fastest(first: Row, other: Row) -> Row:
    """Give `first` with the lower of each time of the two runs; their errors must agree."""
    if (first.tip_max, first.exact_max) != (other.tip_max, other.exact_max):
        raise RuntimeError(f'{first.label}: a repeated run gave other errors '
                           f'({first.tip_max!r} then {other.tip_max!r}): not deterministic')
    first.bare, first.bare_cpu = min(first.bare, other.bare), min(first.bare_cpu, other.bare_cpu)
    first.build = float(np.fmin(first.build, other.build))
    return first


def mark_pareto(rows: list[Row]) -> None:
    """Pareto-optimal in (bare wall time per simulated second, largest tip error)."""
    best = math.inf
    for r in sorted(rows, key=lambda r: (r.bare, r.tip_max)):
        r.pareto = r.tip_max < best
        best = min(best, r.tip_max)


def target_verdict(rows: list[Row]) -> str:
    """Say whether the smooth pulse's front reaches TARGET for the bare model."""
    error, rtf = TARGET
    smooth = [r for r in rows if r.maneuver == 'smooth']
    if not smooth:
        return 'target not judged: the plan has no smooth pulse'
    ok = [r for r in smooth if r.tip_max <= error and 1.0 / r.bare >= rtf]
    head = f'target on the smooth pulse, largest tip error <= {error:.2%} at >= {rtf:g}x (bare)'
    if ok:
        best = max(ok, key=lambda r: 1.0 / r.bare)
        built = f', after a {best.build * 1e3:.1f} ms build' if math.isfinite(best.build) else ''
        return (f'{head}: met by {best.label} ({best.tip_max:.4%} at {1 / best.bare:.0f}x'
                f'{built})')
    within = [r for r in smooth if r.tip_max <= error]
    fastest = max(within, key=lambda r: 1.0 / r.bare) if within else None
    tail = (f'; the fastest within the error is {fastest.label} at {1 / fastest.bare:.0f}x '
            f'wall ({1 / fastest.bare_cpu:.0f}x by its CPU time, {1 / fastest.counted:.0f}x by '
            'the counted table) on this shared machine' if fastest
            else '; no run is within the error')
    return f'{head}: not met{tail}'


# -- outputs ----------------------------------------------------------------------------
CSV_FIELDS = ('maneuver', 'variant', 'method', 'effects', 'size', 'dt_ms', 'tip_max_rel',
              'tip_rms_rel', 'exact_beam_max_rel', 'exact_beam_rms_rel',
              'bare_wall_per_sim_s', 'bare_cpu_per_sim_s', 'build_ms', 'node_wall_per_sim_s',
              'counted_wall_per_sim_s',
              'bare_real_time_factor', 'node_real_time_factor', 'pareto')


def write_csv(rows, path: Path) -> None:
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(CSV_FIELDS)
        for r in rows:
            w.writerow([r.maneuver, r.variant, r.method, r.effects, r.size, f'{r.dt_ms:g}',
                        f'{r.tip_max:.4e}', f'{r.tip_rms:.4e}', f'{r.exact_max:.4e}',
                        f'{r.exact_rms:.4e}', f'{r.bare:.4e}', f'{r.bare_cpu:.4e}',
                        f'{1e3 * r.build:.2f}', f'{r.node:.4e}',
                        f'{r.counted:.4e}', f'{1 / r.bare:.1f}', f'{1 / r.node:.1f}',
                        int(r.pareto)])


def write_markdown(rows, refs, form, verdict, loads, plan_name, command, path: Path) -> None:
    out = ['# Accuracy against cost: the largest tip error against the real-time factor', '',
           f'Generated by `{command}` ({plan_name} plan). Thesis beam '
           '(config/beam_thesis.yaml). Machine: ' + loads + '.', '',
           f'**{verdict}.**', '',
           '![accuracy against cost](accuracy_cost.png)', '',
           '## How to read', '',
           'Each row is one run of a variant (a method and the scene effects it runs with) on '
           'one grid (N; for the modal solution n, its terms) and time step. **tip max / RMS**: '
           'largest and RMS tip-deflection difference over the run from the exact solution of '
           'the model the run simulates, relative to its peak (simple flexure: the modal '
           'series; with centrifugal stiffening: a converged Hermite run; with large '
           'deflections: the geometrically exact reference; see References). '
           '**vs exact beam**: the same against the geometrically exact beam (converged Exudyn '
           'ANCF, docs/study/exact_reference.md, or where it has none the converged '
           "large-deflection model), relative to that beam's peak: where it stops "
           "falling, the linear model's own error is the floor, not the grid. **bare**: wall "
           'time of the model stepping through the maneuver (`methods.simulate` after its '
           '`compile_model`: a node builds once, then steps), per simulated second '
           '(real-time factor = its inverse); **build**: the `compile_model` before it, once '
           'a run (the modal solution: inside its bare time); '
           '**bare (CPU)**: its CPU time instead, less sensitive to a loaded machine. '
           '**node**: the same method, grid and step in `flexbeam_sim.Simulator` (what the '
           f'node runs), ticked free-running as the node ticks it, outputs at {NODE_RATE:g} '
           "Hz with /clock wanted (a /clock subscriber), the maneuver's plateau rate held "
           '(the node itself, with a /clock subscriber, is '
           'measured beside it by `python -m flexbeam_sim.benchmarks.node_cost`, '
           'docs/study/node_cost.md). **counted**: the cost the accuracy target ranks '
           'candidates by (config/step_cost.csv, operation counts at a held rate). **P**: on '
           'the Pareto front of (bare cost, tip max): nothing is both cheaper and more '
           f"accurate. Bare times are the best of {PLANS[plan_name].get('repeats', REPEATS)} "
           'rounds of the whole sweep (the '
           'large-deflection model: one run; every repeat gave the same errors), node times '
           'likewise, on a shared machine: read them as ratios within one run.', '',
           '## Commands', '',
           f'- This run: `{command}`.',
           '- The full plan, for a quiet machine (tens of minutes; writes docs/study/, '
           'config/step_cost.csv and config/model_form.csv): `OPENBLAS_NUM_THREADS=1 python -m '
           'flexbeam_sim.tools.study --plan full --workers 1`.',
           '- The geometrically exact reference it reads (Exudyn, in its own venv): '
           'docs/study/exact_reference.md.',
           "- Where one run's time goes (the build, the held-rate maps, the steps taken one by "
           'one, the products): `python -m flexbeam_sim.benchmarks.maneuver_profile` '
           '(docs/study/maneuver_profile.md).', '',
           '## References', '']
    for ref in refs.values():
        notes = '; '.join(f'{k}: {v}' for k, v in ref.linear_note.items())
        m = ref.maneuver
        out.append(f'- **{ref.name}** ({np.degrees(m.angle):.4g} deg in {m.final_time:.4f} s, '
                   f'ramps {m.ramp:g} s, observed {m.end:g} s): {notes}; geometrically exact: '
                   f'{ref.exact_note}.')
    out += ['', "## The linear model's own error (config/model_form.csv)", '',
            'The stiffened linear model (converged) against the geometrically exact beam, per '
            'maneuver; what `accuracy_target` and the plan printout quote, and where the '
            "node's diagnostics warn:", '',
            '| maneuver | peak tip / L | largest gap | RMS gap | linear model |',
            '|---|---|---|---|---|']
    out += [f"| {r['maneuver']} | {float(r['amplitude']):.2%} | {float(r['gap_max']):.3%} | "
            f"{float(r['gap_rms']):.3%} | {r['linear']} |" for r in form]
    for name in refs:
        sub = [r for r in rows if r.maneuver == name]
        front = sorted((r for r in sub if r.pareto), key=lambda r: r.bare)
        out += ['', f'## {name}', '', 'Pareto front (cheapest first): ' + '; '.join(
            f'{r.label} ({r.tip_max:.3%}, {_rtf(r.bare)}x)' for r in front), '',
            '| variant | N / n | dt (ms) | tip max | tip RMS | vs exact beam max | RTF bare | '
            'RTF bare (CPU) | build (ms) | RTF node | RTF counted | P |',
            '|---|---|---|---|---|---|---|---|---|---|---|---|']
        for r in sub:
            out.append(f'| {r.variant} | {r.size} | {r.dt_ms:g} | {r.tip_max:.2e} | '
                       f'{r.tip_rms:.2e} | {r.exact_max:.2e} | {_rtf(r.bare)} | '
                       f'{_rtf(r.bare_cpu)} | {1e3 * r.build:.1f} | {_rtf(r.node)} | '
                       f'{_rtf(r.counted)} | '
                       f'{"P" if r.pareto else ""} |')
    path.write_text('\n'.join(out) + '\n')


def _rtf(seconds_per_second: float) -> str:
    """Give a real-time factor for a table: whole numbers, two digits below 10."""
    factor = 1.0 / seconds_per_second
    return f'{factor:.0f}' if not math.isfinite(factor) or factor >= 10 else f'{factor:.2g}'


STYLE = {'thesis': ('o', 'tab:red'), 'fd-staggered': ('s', 'tab:blue'),
         'fd-ghost': ('^', 'tab:green'), 'hermite': ('P', 'tab:orange'),
         'hermite-exact': ('X', 'tab:brown'), 'modal': ('D', 'tab:purple')}
EFFECT_SIZE = {'simple flexure': 22, 'stiffened': 60, 'large deflection': 90}


def plot(rows, refs, loads, path: Path, repeats: int = REPEATS) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    names = list(refs)
    fig, axes = plt.subplots(2, len(names), figsize=(5.5 * len(names), 9), sharey=True,
                             squeeze=False)
    floor = 1e-8
    for col, name in enumerate(names):
        sub = [r for r in rows if r.maneuver == name]
        for row, (cost, what) in enumerate((('bare', 'bare model (methods.simulate)'),
                                            ('node', f'as the node ({NODE_RATE:g} Hz '
                                                     'outputs)'))):
            ax = axes[row][col]
            for r in sub:
                x = 1.0 / getattr(r, cost)
                if not math.isfinite(x):
                    continue
                marker, colour = ('*', 'k') if r.effects == 'large deflection' else \
                    STYLE.get(r.method, ('*', 'k'))
                size = EFFECT_SIZE.get(r.effects, 30)
                ax.scatter([x], [max(r.tip_max, floor)], marker=marker, color=colour, s=size,
                           alpha=0.85)
                if math.isfinite(r.exact_max):
                    ax.scatter([x], [max(r.exact_max, floor)], marker=marker, s=size,
                               facecolors='none', edgecolors=colour, alpha=0.85)
            ax.set(xscale='log', yscale='log', title=f'{name}: {what}',
                   xlabel='real-time factor (simulated s / wall s)')
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.grid(True, which='both', alpha=0.25)
        axes[0][col].set_ylabel('largest tip error / peak')
        axes[1][col].set_ylabel('largest tip error / peak')
    handles = [plt.Line2D([], [], marker=mk, color=c, ls='', label=k)
               for k, (mk, c) in STYLE.items()]
    handles += [plt.Line2D([], [], marker='o', color='k', ls='',
                           label="filled: vs its model's exact solution"),
                plt.Line2D([], [], marker='o', color='k', mfc='none', ls='',
                           label='open: vs geometrically exact beam'),
                plt.Line2D([], [], marker='o', color='grey', ls='', ms=9,
                           label='large: with centrifugal stiffening'),
                plt.Line2D([], [], marker='*', color='k', ls='', ms=9,
                           label='hermite, large deflection (geometrically exact)')]
    axes[0][-1].legend(handles=handles, fontsize=7, loc='lower left')
    fig.suptitle('flexbeam_sim, thesis beam: largest tip error against real-time factor, '
                 'against the exact solution of the model each run simulates (filled) and a '
                 'geometrically exact beam (open)', fontsize=10)
    fig.text(0.01, 0.005, f'machine: {loads}; bare: best of {repeats} rounds, shared machine',
             fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_tables(beam_si, log) -> list[dict]:
    """Write config/step_cost.csv (counts) and config/model_form.csv; give the latter's rows."""
    scene = load_scene('scenes/thesis.yaml')
    table = step_cost.rows(scene, accuracy.GRIDS, accuracy.TIME_STEPS)
    step_cost.write(config_dir() / step_cost.TABLE, table)
    log(f'wrote {config_dir() / step_cost.TABLE} ({len(table)} rows, counted)')
    form = model_form_rows(beam_si, log)
    if form:
        with open(config_dir() / model_form.TABLE, 'w', newline='') as f:
            w = csv.DictWriter(f, ('maneuver', 'amplitude', 'gap_max', 'gap_rms', 'linear'))
            w.writeheader()
            w.writerows(form)
        log(f'wrote {config_dir() / model_form.TABLE}')
    return form


def shipped_model_form() -> list[dict]:
    """Give the rows of config/model_form.csv as they are (empty if none)."""
    path = config_dir() / model_form.TABLE
    if not path.exists():
        return []
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def run(out_dir: Path, plan_name: str = 'reduced', log=_log, executor=None,
        tables: bool = True, command: str = 'python -m flexbeam_sim.tools.study') -> list[Row]:
    plan = PLANS[plan_name]
    out_dir.mkdir(parents=True, exist_ok=True)
    beam_si = load_beam(default_beam_file())
    started = time.perf_counter()
    before = load_text()
    form = write_tables(beam_si, log) if tables else shipped_model_form()
    rows, refs = sweep(beam_si, plan, log, executor)
    loads = f'{before} at the start, {load_text()} at the end'
    verdict = target_verdict(rows)
    write_csv(rows, out_dir / 'accuracy_cost.csv')
    write_markdown(rows, refs, form, verdict, loads, plan_name, command,
                   out_dir / 'accuracy_cost.md')
    plot(rows, refs, loads, out_dir / 'accuracy_cost.png', plan.get('repeats', REPEATS))
    print(verdict)
    print(f'machine: {loads}')
    for suffix in ('md', 'csv', 'png'):
        print(f"wrote {out_dir / ('accuracy_cost.' + suffix)}")
    log(f'study took {time.perf_counter() - started:.1f} s')
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'study',
                        help='output folder')
    parser.add_argument('--plan', choices=tuple(PLANS), default='reduced',
                        help='full (a quiet machine, tens of minutes), reduced, quick (tests)')
    parser.add_argument('--no-tables', action='store_true',
                        help='leave config/step_cost.csv and config/model_form.csv as they are')
    executors.add_arguments(parser)
    args = parser.parse_args(argv)
    executor = executors.make_executor(args.workers, args.scheduler)
    command = 'python -m flexbeam_sim.tools.study ' + ' '.join(argv or sys.argv[1:])
    try:
        run(args.out, args.plan, executor=executor, tables=not args.no_tables,
            command=command.strip())
    finally:
        if hasattr(executor, 'close'):
            executor.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
