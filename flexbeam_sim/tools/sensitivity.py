"""
Insensitivity curves and a Monte-Carlo check: python -m flexbeam_sim.sensitivity.

    python -m flexbeam_sim.sensitivity [--out docs/sensitivity] [--samples 100]
                                       [--workers N | --scheduler ADDRESS] [--quick]

1. Curves: the residual vibration of the first mode that each shape
   (rectangular, smoothed, ZV, ZVD, EI; all on the thesis's 90 degree turn
   with the k = 6 cancelling te) leaves when the true frequency is off by
   -30 % .. +30 %, as a percentage of the unshaped pulse's residual
   (planning/sensitivity.py), on the thesis case (the exact modal solution)
   and on the payload scene (config/scenes/payload.yaml; its frequencies from
   the planner's reference grid, since the modal solution has no payload).
   Writes curves.csv and curves.png.

2. Monte Carlo: each shape, planned for the nominal thesis beam on the
   simulator's grid, runs in the simulator's model on beams drawn at random
   (the same draws for every shape), the hub angle prescribed at every
   1 ms step as the simulator's loop does:

   - bending stiffness E I: nominal x uniform(0.85, 1.15)
   - hub inertia: nominal x uniform(0.8, 1.2)
   - tip payload mass: uniform(0, 2 g) (the beam is 33 g), no own inertia

   and reports the first mode's residual tip amplitude after the maneuver:
   median and 95th percentile per shape, in mm and in % of the nominal
   unshaped pulse's residual.  Writes monte_carlo.csv and monte_carlo.png.
   The runs are batches of arms (model/batch.py): a group of one arm per
   shape for each drawn beam, CHUNK beams a batch; the batches go through
   flexbeam_sim.tools.executor: a local process pool (every core) or,
   with --scheduler, a Dask cluster.  A run that passes the validity limit
   (plant.VALIDITY_LIMIT) stops there and counts as failed.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path
import sys
import time

from flexbeam_sim.model.batch import ArmBatch
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.params import BeamParameters
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.scene import Scene
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import planner
from flexbeam_sim.planning import sensitivity
from flexbeam_sim.tools import executor as executors
import numpy as np

ANGLE = math.pi / 2
K_INDEX = 6
CURVE_ERRORS = np.linspace(-0.30, 0.30, 601)
GRID_POINTS = 20            # the simulator's default grid, method and step
METHOD = 'hermite'          # the batch's model
TIME_STEP = 1e-3            # s
SETTLE_STEPS = 10           # steps after the longest command's end
CHUNK = 25                  # drawn beams a batch (a task of the executor; docs/batch.md)
STIFFNESS = (0.85, 1.15)    # uniform factor on E I
HUB_INERTIA = (0.8, 1.2)    # uniform factor on the hub inertia
PAYLOAD_MASS = (0.0, 2e-3)  # kg, uniform
SEED = 15


# -- the curves ------------------------------------------------------------------
def planning_models():
    """(name, planning model) of the thesis case and of the payload scene."""
    thesis = planner.PlanningModel(load_beam(default_beam_file()))
    scene = load_scene('scenes/payload.yaml')
    effects = scene.undamped().compiled_effects()
    return [('thesis', thesis), ('payload', planner.PlanningModel(scene.beam, effects=effects))]


def curves(log) -> list:
    """Rows (case, shape, duration s, error, fraction, amplitude m)."""
    rows = []
    for case, model in planning_models():
        for shape in planner.SHAPES:
            plan = planner.plan_maneuver(model, ANGLE, k=K_INDEX, shape=shape)
            result = sensitivity.sensitivity(plan, CURVE_ERRORS)
            lo, hi = sensitivity.band_width(plan)
            log(f'curves: {case:8s} {shape:12s} duration {plan.duration:7.3f} s, '
                f'band under 5 %: {hi - lo:6.1%} ({lo:+.1%}..{hi:+.1%})')
            rows += [(case, shape, plan.duration, float(e), float(f), float(a))
                     for e, f, a in zip(result.errors, result.fraction, result.amplitude)]
    return rows


def plot_curves(rows, path: Path) -> None:
    plt = _pyplot()
    cases = list(dict.fromkeys(r[0] for r in rows))
    fig, axes = plt.subplots(2, len(cases), figsize=(6 * len(cases), 8), sharex=True,
                             squeeze=False)
    for column, case in enumerate(cases):
        top, bottom = axes[0][column], axes[1][column]
        for shape in planner.SHAPES:
            sub = [r for r in rows if r[0] == case and r[1] == shape]
            errors = [100 * r[3] for r in sub]
            top.plot(errors, [100 * r[4] for r in sub], label=f'{shape} ({sub[0][2]:.2f} s)')
            bottom.plot(errors, [max(1e3 * r[5], 1e-6) for r in sub], label=shape)
        top.axhline(100 * sensitivity.BAND_LEVEL, color='grey', ls=':', lw=0.8)
        top.set(title=f'{case}: 90 deg, k = {K_INDEX}', ylim=(0, 100))
        bottom.set(xlabel='frequency error (%)', yscale='log', ylim=(1e-3, 300))
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
        top.legend(fontsize=8)
    axes[0][0].set_ylabel("residual, % of the unshaped pulse's")
    axes[1][0].set_ylabel('residual tip amplitude (mm)')
    fig.suptitle('Insensitivity curves of the first mode (dotted: 5 %)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- the Monte Carlo --------------------------------------------------------------
@dataclass(frozen=True)
class Draw:
    """One random beam: factors on the nominal E I and hub inertia, payload kg."""

    index: int
    stiffness: float
    hub_inertia: float
    payload_mass: float


@dataclass(frozen=True)
class Task:
    """Every shape's command on some drawn beams: one batch of arms."""

    shapes: tuple             # names
    rates: tuple              # per shape, the hub rate of every step (rad/s), equal lengths
    draws: tuple              # Draw
    beam: BeamParameters      # the nominal beam the draws scale


def draws(count: int, seed: int = SEED) -> list:
    rng = np.random.default_rng(seed)
    return [Draw(i, float(rng.uniform(*STIFFNESS)), float(rng.uniform(*HUB_INERTIA)),
                 float(rng.uniform(*PAYLOAD_MASS))) for i in range(count)]


def step_rates(times, rates, steps: int) -> np.ndarray:
    """Give each step's mean rate of a held-rates command (its angle at every step's end)."""
    angle = VelocitySteps(tuple(times), tuple(rates)).angle(np.arange(steps + 1) * TIME_STEP)
    return np.diff(angle) / TIME_STEP


def drawn_plant(draw: Draw, nominal: BeamParameters) -> Plant:
    """Give the simulator's arm of one drawn beam."""
    beam = dataclasses.replace(nominal, youngs_modulus=nominal.youngs_modulus * draw.stiffness,
                               hub_inertia=nominal.hub_inertia * draw.hub_inertia)
    scene = Scene.from_beam(beam, payload_mass=draw.payload_mass)
    return Plant(scene, GRID_POINTS, TIME_STEP, METHOD)


def first_mode_residual(plant: Plant, flat_state) -> tuple:
    """Give (residual tip amplitude m, frequency Hz) of the first mode at a model state (x, x')."""
    model = plant.model
    state = model.initial_state()
    model.set_flat_state(state, np.asarray(flat_state, dtype=float))
    frequency, shapes = model.modes(1)
    tip = abs(float(shapes[model.deflection_index[-1], 0]))
    amplitude = float(model.mode_amplitudes(state, 1)[0]) * tip * plant.beam.length
    return amplitude, float(frequency[0]) / plant.beam.time_scale / (2 * math.pi)


def run_task(task: Task) -> tuple:
    """
    Return ((residual m or nan past the limit, f1 Hz) per draw and shape, wall s, CPU s).

    One batch: a group of one arm per shape for every drawn beam.
    """
    start, cpu = time.perf_counter(), time.process_time()
    plants = [drawn_plant(d, task.beam) for d in task.draws]
    batch = ArmBatch.grouped(plants, len(task.shapes))
    for row in np.array(task.rates).T:
        batch.step_velocity(np.tile(row, len(plants)))
    states, fault = batch.beam_state, batch.fault
    results = []
    for g, plant in enumerate(plants):
        for j in range(len(task.shapes)):
            arm = g * len(task.shapes) + j
            amplitude, f1 = first_mode_residual(plant, states[arm])
            results.append((math.nan if fault[arm] else amplitude, f1))
    return results, time.perf_counter() - start, time.process_time() - cpu


def run_alone(task: Task) -> list:
    """Give run_task's results with every arm a Plant stepped on its own (the reference)."""
    results = []
    for draw in task.draws:
        for rates in task.rates:
            plant = drawn_plant(draw, task.beam)
            for rate in rates:
                if plant.validity() is not None:
                    break
                plant.step_velocity(float(rate))
            amplitude, f1 = first_mode_residual(plant, plant.model.flat_state(plant.state))
            results.append((amplitude if plant.validity() is None else math.nan, f1))
    return results


def monte_carlo_tasks(samples: int, chunk: int = CHUNK) -> tuple:
    """Give (tasks, plans by shape, nominal exact planning model) of the Monte Carlo."""
    model = planner.PlanningModel(load_beam(default_beam_file()), GRID_POINTS, METHOD, TIME_STEP)
    exact = planner.PlanningModel(model.beam)
    plans = {shape: planner.plan_maneuver(model, ANGLE, k=K_INDEX, shape=shape)
             for shape in planner.SHAPES}
    steps = max(math.ceil(p.profile.times[-1] / TIME_STEP) for p in plans.values()) \
        + SETTLE_STEPS
    rates = tuple(tuple(step_rates(p.profile.times, p.profile.rates, steps))
                  for p in plans.values())
    sample = draws(samples)
    tasks = [Task(tuple(plans), rates, tuple(sample[i:i + chunk]), model.beam)
             for i in range(0, samples, chunk)]
    return tasks, plans, exact


def monte_carlo(samples: int, executor, log) -> tuple:
    """Return rows (shape, draw, residual m, f1 Hz, % of unshaped) and the wall time."""
    tasks, plans, exact = monte_carlo_tasks(samples)
    log(f'Monte Carlo: {samples * len(plans)} runs ({samples} beams x {len(plans)} shapes) '
        f'in {len(tasks)} batch(es) on {executor.describe()}')
    started = time.perf_counter()

    def progress(done, total):
        elapsed = time.perf_counter() - started
        log(f'  [{done:5d}/{total}] batches, {elapsed:7.1f} s')

    results = executor.map(run_task, tasks, progress)
    wall = time.perf_counter() - started
    rows = []
    for task, (runs, run_wall, run_cpu) in zip(tasks, results):
        share = len(runs)
        arms = [(d, s) for d in task.draws for s in task.shapes]
        for (amplitude, f1), (d, shape) in zip(runs, arms):
            unshaped = sensitivity.unshaped_residual_per_rate(exact) * plans[shape].rate
            rows.append((shape, d.index, d.stiffness, d.hub_inertia, d.payload_mass,
                         amplitude, f1, amplitude / unshaped, run_wall / share,
                         run_cpu / share))
    return rows, wall, {s: p.duration for s, p in plans.items()}


def summary(rows, durations) -> list:
    """Lines: median and p95 of the residual per shape (a run past the limit counts as worst)."""
    lines = [f'{"shape":12s} {"duration":>9s} {"median":>10s} {"p95":>10s} '
             f'{"median %":>9s} {"p95 %":>7s} {"past limit":>10s}']
    for shape in planner.SHAPES:
        amp = np.array([r[5] for r in rows if r[0] == shape])
        frac = np.array([r[7] for r in rows if r[0] == shape])
        if not len(amp):
            continue
        past = int(np.isnan(amp).sum())
        cells = [_percentile(amp, q) for q in (50, 95)] + [_percentile(frac, q) for q in (50, 95)]
        text = [f'{v * 1e3:7.3f} mm' if math.isfinite(v) else f'{"past":>10s}' for v in cells[:2]]
        text += [f'{v:9.2%}' if math.isfinite(v) else f'{"past":>9s}' for v in cells[2:3]]
        text += [f'{v:7.2%}' if math.isfinite(v) else f'{"past":>7s}' for v in cells[3:]]
        lines.append(f'{shape:12s} {durations[shape]:8.3f}s ' + ' '.join(text) + f' {past:10d}')
    return lines


def _percentile(values, q: float) -> float:
    """Give the q-th percentile with a run past the validity limit (nan) as the largest."""
    values = np.sort(np.where(np.isnan(values), np.inf, values))
    at = q / 100.0 * (len(values) - 1)      # numpy's linear rule, inf kept as inf
    low, share = int(math.floor(at)), at - math.floor(at)
    if share == 0.0 or values[low + 1] == values[low]:
        return float(values[low])
    return float(values[low] + share * (values[low + 1] - values[low]))


def plot_monte_carlo(rows, path: Path) -> None:
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    data = [[100 * r[7] for r in rows if r[0] == s and math.isfinite(r[7])]
            for s in planner.SHAPES]
    left.boxplot(data, whis=(5, 95), showfliers=False)
    left.set_xticks(range(1, len(planner.SHAPES) + 1), planner.SHAPES)
    left.set(ylabel="residual, % of the nominal unshaped pulse's",
             title='first-mode residual (box: quartiles, whiskers: 5-95 %)')
    left.grid(alpha=0.3)
    for shape in planner.SHAPES:
        sub = [r for r in rows if r[0] == shape]
        right.scatter([r[6] for r in sub], [100 * r[7] for r in sub], s=8, label=shape)
    right.set(xlabel='first natural frequency of the drawn beam (Hz)', yscale='log',
              title='each run')
    right.grid(alpha=0.3)
    right.legend(fontsize=8)
    fig.suptitle('Monte Carlo in the simulator: E I, hub inertia and payload drawn at random')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def profile_one_run() -> int:
    """Print where one Monte-Carlo batch (8 drawn beams, every shape) spends its time."""
    import cProfile
    import pstats
    tasks, _, _ = monte_carlo_tasks(8)
    profiler = cProfile.Profile()
    profiler.enable()
    runs, wall, _ = run_task(tasks[0])
    profiler.disable()
    print(f'one batch of {len(runs)} arms: {wall:.3f} s wall ({len(tasks[0].rates[0])} steps '
          f'of {TIME_STEP * 1e3:g} ms, N = {GRID_POINTS})')
    pstats.Stats(profiler).sort_stats('tottime').print_stats(10)
    return 0


def write_csv(path: Path, header, rows) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def run(out_dir: Path, samples: int, executor, log) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    curve_rows = curves(log)
    write_csv(out_dir / 'curves.csv', ('case', 'shape', 'duration_s', 'frequency_error',
                                       'residual_fraction', 'residual_tip_m'), curve_rows)
    plot_curves(curve_rows, out_dir / 'curves.png')
    rows, wall, durations = monte_carlo(samples, executor, log)
    write_csv(out_dir / 'monte_carlo.csv',
              ('shape', 'draw', 'stiffness_factor', 'hub_inertia_factor', 'payload_kg',
               'residual_tip_m', 'f1_hz', 'residual_fraction', 'run_wall_s', 'run_cpu_s'), rows)
    plot_monte_carlo(rows, out_dir / 'monte_carlo.png')
    failed = sum(1 for r in rows if math.isnan(r[5]))
    print(f'Monte Carlo, {len(rows)} runs in {wall:.1f} s wall on {executor.describe()} '
          f'(per run inside a worker: mean {np.mean([r[8] for r in rows]):.4f} s wall, '
          f'{np.mean([r[9] for r in rows]):.4f} s CPU; {failed} past the validity limit)')
    for line in summary(rows, durations):
        print('  ' + line)
    for name in ('curves.csv', 'curves.png', 'monte_carlo.csv', 'monte_carlo.png'):
        print(f'wrote {out_dir / name}')
    return {'curves': curve_rows, 'monte_carlo': rows, 'wall': wall}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('docs/sensitivity'), help='output folder')
    parser.add_argument('--samples', type=int, default=100,
                        help='random beams of the Monte Carlo (each runs every shape)')
    parser.add_argument('--quick', action='store_true', help='8 beams, for a smoke test')
    parser.add_argument('--profile', action='store_true',
                        help='profile one Monte-Carlo run here (cProfile) and exit')
    executors.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error(f'--samples must be at least 1, got {args.samples}')

    def log(message):
        print(message, file=sys.stderr, flush=True)

    if args.profile:
        return profile_one_run()
    executor = executors.make_executor(args.workers, args.scheduler)
    try:
        run(args.out, 8 if args.quick else args.samples, executor, log)
    finally:
        if hasattr(executor, 'close'):
            executor.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
