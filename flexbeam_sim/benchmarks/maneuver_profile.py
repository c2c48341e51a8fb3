"""
Where one study run's time goes: python -m flexbeam_sim.benchmarks.maneuver_profile.

    [--maneuver smooth] [--method hermite-exact] [--grid-points 20] [--time-step-ms 4]
    [--effects simple|stiffened] [--rounds 5]

The run is the study's (tools/study.py `measure`): `compile_model`, then
`drive_profile` through the maneuver.  It prints the best wall time of
`rounds` runs, then one run under cProfile split into the parts of a
profile run: the build, the held stretches' maps (built once per held
rate and piece duration), the steps taken one by one (curved ramp steps
and the steps that split at a breakpoint), the held stretches' products
and outputs, and the plan of the steps.  cProfile inflates Python calls,
so read the parts as shares, the best wall time as the cost.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

from flexbeam_sim.model import methods
from flexbeam_sim.model import transition
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.effects import SIMPLE_FLEXURE
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import model_form

EFFECTS = {'simple': SIMPLE_FLEXURE, 'stiffened': Effects(centrifugal_stiffening=True)}
# (label, function): the cumulative time of each inside the run
PARTS = (
    ('build (compile_model)', methods.compile_model),
    ('held-rate maps (HeldRate, once per rate)', transition.HeldRate.__init__),
    ('steps one by one (step_rates)', HermiteModel.step_rates),
    ('held stretches: products and outputs (follow)', transition.HeldRate.follow),
    ('plan: pieces of split and curved steps', transition.plan_steps),
    ('plan: held lengths', transition._held_lengths),
)


def _build(beam_si, maneuver, method: str, grid: int, step_ms: float, effects):
    """Give (model, profile, steps) of the run, the model compiled (the run's build)."""
    beam, ts = beam_si.nondimensional(), beam_si.time_scale
    count = int(round(maneuver.end / (step_ms * 1e-3)))
    model = methods.compile_model(beam, grid, step_ms * 1e-3 / ts, method, effects)
    return model, maneuver.profile(ts), count


def one_run(*run):
    return drive_profile(*_build(*run))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--maneuver', default='smooth', choices=model_form.REFERENCE_MANEUVERS)
    parser.add_argument('--method', default='hermite-exact', choices=methods.METHODS)
    parser.add_argument('--grid-points', type=int, default=20)
    parser.add_argument('--time-step-ms', type=float, default=4.0)
    parser.add_argument('--effects', default='simple', choices=EFFECTS)
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args(argv)
    beam_si = load_beam(default_beam_file())
    maneuver = model_form.REFERENCE_MANEUVERS[args.maneuver]
    run = (beam_si, maneuver, args.method, args.grid_points, args.time_step_ms,
           EFFECTS[args.effects])
    times = [_timed(run) for _ in range(args.rounds)]
    build, bare = min(t[0] for t in times), min(t[1] for t in times)
    print(f'{args.maneuver}, {args.method} N = {args.grid_points}, dt = {args.time_step_ms:g} '
          f'ms, {args.effects}: best of {args.rounds} runs, build {build * 1e3:.1f} ms, then '
          f'{bare * 1e3:.1f} ms for {maneuver.end:g} s simulated ({maneuver.end / bare:.0f}x '
          f'real time bare, as the study counts it; {maneuver.end / (build + bare):.0f}x with '
          f'the build); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores')
    profile = cProfile.Profile()
    profile.runcall(one_run, *run)
    stats = pstats.Stats(profile).stats
    # a value is (primitive calls, calls, own time, cumulative time, callers)
    total = next(v[3] for (path, _, func), v in stats.items()
                 if path.endswith('maneuver_profile.py') and func == 'one_run')
    print(f'under cProfile: {total * 1e3:.1f} ms in all')
    for label, function in PARTS:
        code = function.__code__
        found = [(v[1], v[3]) for key, v in stats.items()
                 if key == (code.co_filename, code.co_firstlineno, code.co_name)]
        calls = sum(cc for cc, _ in found)
        spent = sum(ct for _, ct in found)
        print(f'  {label:48s} {spent * 1e3:7.1f} ms  {spent / total:6.1%}  ({calls} calls)')
    return 0


def _timed(run) -> tuple[float, float]:
    """Give the wall seconds of one run's build and of its stepping, apart (as the study)."""
    start = time.perf_counter()
    built_run = _build(*run)
    built = time.perf_counter()
    drive_profile(*built_run)
    return built - start, time.perf_counter() - built


if __name__ == '__main__':
    raise SystemExit(main())
