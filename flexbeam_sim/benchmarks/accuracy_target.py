"""
What the accuracy target picks in each scene, and the true errors of the pick.

For each scene and target it prints the pick (method, N, dt), the errors it
expects (tip deflection over the horizon, first frequency), and the errors
measured against references that are not the estimator's own:

- tip deflection, RMS and largest difference over the horizon relative to
  the reference's peak: on the thesis, the thesis pulse (pi/2 rad, k = 6,
  observed over the default horizon, about 1.2 te) against the exact modal
  solution (60 modes); on the other scenes, a jump of the hub's rate from
  rest to the top of the judged spin range, held over the horizon, against
  a converged simulation (REFERENCE: hermite, N = 80, dt = 0.25 ms);
- first frequency: thesis, the exact modal solution; stiffened, hub radius
  0, mu = 10 and 50: the published flapwise frequency (11.2023 and 51.0805),
  in-plane sqrt(flap^2 - mu^2), against the frequency read off the tip after
  a smooth spin-up and a hold (benchmarks.spin_hold); payload: the
  estimator's converged reference (the tests check it against the tip-body
  frequency equation).

With --sweep it prints instead, for the thesis pulse, the estimated
against the true RMS tip error of every method on a ladder of grids and
steps (does the estimate track the error?).

    python -m flexbeam_sim.benchmarks.accuracy_target [--targets 0.01 0.005] [--sweep]
"""
from __future__ import annotations

import argparse
from functools import lru_cache
import math
import time

from flexbeam_sim.benchmarks.spin_hold import FLAPWISE_AT_50
from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy
from flexbeam_sim.sim.spin_hold import spin_unit
from flexbeam_sim.sim.spin_hold import spin_up_and_hold
from flexbeam_sim.sim.spin_hold import stiffened_scene
import numpy as np

# Published first flapwise frequencies of a cantilever spinning about its root
# (units sqrt(EI / (rho A L^4))): Wright et al. 1982 at mu = 10, issue 10 at 50.
FLAPWISE = {10.0: 11.2023, 50.0: FLAPWISE_AT_50}
REFERENCE = ('hermite', 80, 2.5e-4)     # method, N, dt (s) of the converged simulation


def _model(choice, scene):
    return methods.compile_scene(scene, choice.grid_points,
                                 choice.time_step / scene.beam.time_scale, choice.method)


def thesis_errors(choice, scene) -> tuple[str, str]:
    nd = scene.beam.nondimensional()
    w1 = ModalBeam.build(nd, 1).frequency[0]
    own = _model(choice, scene).step_frequency(1, 0.0)
    te = cancelling_final_time(w1, math.pi / 2, 6)
    profile = rectangular_pulse(math.pi / 2 / te, te)
    dt = choice.time_step / scene.beam.time_scale
    end = choice.horizon / scene.beam.time_scale
    sim = methods.simulate(nd, profile, end, choice.method, grid_points=choice.grid_points,
                           time_step=dt)
    exact = methods.exact_solution(nd, profile, end, time_step=dt, n_modes=60)
    largest, rms = methods.relative_error(sim.tip_deflection, exact.tip_deflection)
    return (f'RMS {rms:.3%}, largest {largest:.3%} (thesis pulse, exact modal solution)',
            f'{own / w1 - 1:+.3%}')


@lru_cache(maxsize=8)
def _reference_jump(scene, rate: float, horizon: float):
    method, n, dt = REFERENCE
    return _jump(scene, rate, horizon, method, n, dt)


def _jump(scene, rate, horizon, method, grid_points, time_step):
    """Give the tip deflection after a jump of the hub's rate from rest to `rate` (rad/s)."""
    nd = scene.beam.nondimensional()
    scale = scene.beam.time_scale
    profile = VelocitySteps((0.0,), (rate * scale,))
    run = methods.simulate(nd, profile, horizon / scale, method, grid_points=grid_points,
                           time_step=time_step / scale, effects=scene.compiled_effects())
    return run.t * scale, run.tip_deflection


def jump_errors(choice, scene) -> str:
    """Give the tip error of the pick after a rate jump, against the converged simulation."""
    t_ref, reference = _reference_jump(scene, choice.top_rate, choice.horizon)
    t, own = _jump(scene, choice.top_rate, choice.horizon, choice.method, choice.grid_points,
                   choice.time_step)
    largest, rms = methods.relative_error(own, np.interp(t, t_ref, reference))
    return (f'RMS {rms:.3%}, largest {largest:.3%} (rate jump to {choice.top_rate:.4g} rad/s, '
            f'{REFERENCE[0]} N = {REFERENCE[1]}, {REFERENCE[2] * 1e3:g} ms)')


def spin_errors(choice, mu) -> str:
    reference = math.sqrt(FLAPWISE[mu] ** 2 - mu ** 2)
    run = spin_up_and_hold(mu, choice.grid_points, choice.time_step, spin_up=20.0, hold=8.0,
                           offset=0.37, method=choice.method)
    return f'{run.frequency / reference - 1:+.3%} (spin-up and hold, published reference)'


def payload_errors(choice, scene) -> str:
    reference = accuracy._reference(scene, 0.0)[0][0]
    own = _model(choice, scene).step_frequency(1, 0.0)
    return f'{own / reference - 1:+.3%} (at rest, converged reference)'


def sweep(horizon: float) -> None:
    """Print the estimated against the true tip error on the thesis pulse, per candidate."""
    scene = load_scene('scenes/thesis.yaml')
    nd = scene.beam.nondimensional()
    te = cancelling_final_time(ModalBeam.build(nd, 1).frequency[0], math.pi / 2, 6)
    profile = rectangular_pulse(math.pi / 2 / te, te)
    rates = (0.0, math.pi / 2 / te)            # the pulse's own spin range
    end = horizon / scene.beam.time_scale
    print('| method | N | dt (ms) | estimated RMS tip error | true | true / estimated |')
    print('|---|---|---|---|---|---|')
    for name in methods.METHODS:
        for n in (8, 14, 20, 40, 80):
            for dt in (4e-3, 1e-3, 2.5e-4):
                estimate = accuracy.expected_error(scene, name, n, dt, rates, end)
                if estimate is None:
                    continue
                step = dt / scene.beam.time_scale
                sim = methods.simulate(nd, profile, end, name, grid_points=n, time_step=step)
                exact = methods.exact_solution(nd, profile, end, time_step=step, n_modes=60)
                rms = methods.relative_error(sim.tip_deflection, exact.tip_deflection)[1]
                print(f'| {name} | {n} | {dt * 1e3:g} | {estimate[3]:.3%} | {rms:.3%} | '
                      f'{rms / estimate[3]:.2f} |', flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--targets', type=float, nargs='+', default=[0.01, 0.005])
    parser.add_argument('--horizon', type=float, default=accuracy.DEFAULT_HORIZON,
                        help='seconds of simulated motion the tip error is judged over')
    parser.add_argument('--sweep', action='store_true',
                        help='the estimate against the true tip error on the thesis pulse')
    args = parser.parse_args(argv)
    if args.sweep:
        sweep(args.horizon)
        return 0
    stiff = stiffened_scene(hub_radius=0.0)
    unit = spin_unit(stiff.beam)
    cases = [('thesis', load_scene('scenes/thesis.yaml'), 10.0, None),
             ('stiffened, mu = 10', stiff, 10.0 / unit, 10.0),
             ('stiffened, mu = 50', stiff, 50.0 / unit, 50.0),
             ('payload', load_scene('scenes/payload.yaml'), 10.0, None)]
    print(f'horizon {args.horizon:g} s')
    print('| scene | max rate (rad/s) | target | pick | expected tip / frequency error '
          '| true tip error | true first frequency error |')
    print('|---|---|---|---|---|---|---|')
    for name, scene, rate, mu in cases:
        for target in args.targets:
            start = time.perf_counter()
            try:
                choice = accuracy.choose(target, scene, rate, horizon=args.horizon)
            except accuracy.AccuracyError as err:
                print(f'| {name} | {rate:.4g} | {target:g} | {err} | | | |')
                continue
            took = time.perf_counter() - start
            if mu is not None:
                tip, frequency = jump_errors(choice, scene), spin_errors(choice, mu)
            elif scene.effects.payload_mass:
                tip, frequency = jump_errors(choice, scene), payload_errors(choice, scene)
            else:
                tip, frequency = thesis_errors(choice, scene)
            print(f'| {name} | {rate:.4g} | {target:g} | {choice.method}, N = '
                  f'{choice.grid_points}, dt = {choice.time_step * 1e3:g} ms (chosen in '
                  f'{took:.1f} s) | {choice.expected_tip_error:.3%} / '
                  f'{choice.expected_error:.3%} (mode {choice.worst_mode} at '
                  f'{choice.worst_rate:.4g} rad/s) | {tip} | {frequency} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
