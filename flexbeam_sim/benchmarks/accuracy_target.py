"""
What the accuracy target picks in each scene, and the true error of the pick.

For each scene and target it prints the pick (method, N, dt), the error it
expects, and the errors measured against references that are not the
estimator's own:

- thesis: the exact modal solution (60 modes): the first frequency, and the
  tip deflection over the thesis pulse (pi/2 rad, k = 6, to 1.2 te; RMS
  and largest difference over the reference's peak);
- stiffened, hub radius 0, mu = 10 and 50: the published flapwise
  frequency (11.2023 and 51.0805), in-plane sqrt(flap^2 - mu^2), against
  the frequency read off the tip after a smooth spin-up and a hold
  (benchmarks.spin_hold);
- payload: the first frequency against the estimator's converged reference
  (the tests check it against the tip-body frequency equation).

    python -m flexbeam_sim.benchmarks.accuracy_target [--targets 0.01 0.001]
"""
from __future__ import annotations

import argparse
import math
import time

from flexbeam_sim.benchmarks.spin_hold import FLAPWISE_AT_50
from flexbeam_sim.benchmarks.spin_hold import spin_unit
from flexbeam_sim.benchmarks.spin_hold import spin_up_and_hold
from flexbeam_sim.benchmarks.spin_hold import stiffened_scene
from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy

# Published first flapwise frequencies of a cantilever spinning about its root
# (units sqrt(EI / (rho A L^4))): Wright et al. 1982 at mu = 10, issue 10 at 50.
FLAPWISE = {10.0: 11.2023, 50.0: FLAPWISE_AT_50}


def _model(choice, scene):
    return methods.compile_scene(scene, choice.grid_points,
                                 choice.time_step / scene.beam.time_scale, choice.method)


def thesis_errors(choice, scene) -> str:
    nd = scene.beam.nondimensional()
    w1 = ModalBeam.build(nd, 1).frequency[0]
    own = _model(choice, scene).step_frequency(1, 0.0)
    te = cancelling_final_time(w1, math.pi / 2, 6)
    profile = rectangular_pulse(math.pi / 2 / te, te)
    dt = choice.time_step / scene.beam.time_scale
    end = 1.2 * te
    sim = methods.simulate(nd, profile, end, choice.method, grid_points=choice.grid_points,
                           time_step=dt)
    exact = methods.exact_solution(nd, profile, end, time_step=dt, n_modes=60)
    largest, rms = methods.relative_error(sim.tip_deflection, exact.tip_deflection)
    return (f'first frequency {own / w1 - 1:+.3%}; thesis pulse tip error RMS {rms:.2%}, '
            f'largest {largest:.2%}')


def spin_errors(choice, mu) -> str:
    reference = math.sqrt(FLAPWISE[mu] ** 2 - mu ** 2)
    run = spin_up_and_hold(mu, choice.grid_points, choice.time_step, spin_up=20.0, hold=8.0,
                           offset=0.37, method=choice.method)
    return (f'in-plane first frequency read off the tip after spin-up and hold '
            f'{run.frequency / reference - 1:+.3%} (reference {reference:.5f})')


def payload_errors(choice, scene) -> str:
    reference = accuracy._reference(scene, 0.0)[0][0]
    own = _model(choice, scene).step_frequency(1, 0.0)
    return f'first frequency at rest {own / reference - 1:+.3%} (converged reference)'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--targets', type=float, nargs='+', default=[0.01, 0.001])
    args = parser.parse_args(argv)
    stiff = stiffened_scene(hub_radius=0.0)
    unit = spin_unit(stiff.beam)
    cases = [('thesis', load_scene('scenes/thesis.yaml'), 10.0, None),
             ('stiffened, mu = 10', stiff, 10.0 / unit, 10.0),
             ('stiffened, mu = 50', stiff, 50.0 / unit, 50.0),
             ('payload', load_scene('scenes/payload.yaml'), 10.0, None)]
    print('| scene | max rate (rad/s) | target | pick | expected | true |')
    print('|---|---|---|---|---|---|')
    for name, scene, rate, mu in cases:
        for target in args.targets:
            start = time.perf_counter()
            try:
                choice = accuracy.choose(target, scene, rate)
            except accuracy.AccuracyError as err:
                print(f'| {name} | {rate:.4g} | {target:g} | {err} | | |')
                continue
            took = time.perf_counter() - start
            if mu is not None:
                true = spin_errors(choice, mu)
            elif scene.payload_mass:
                true = payload_errors(choice, scene)
            else:
                true = thesis_errors(choice, scene)
            print(f'| {name} | {rate:.4g} | {target:g} | {choice.method}, N = '
                  f'{choice.grid_points}, dt = {choice.time_step * 1e3:g} ms (chosen in '
                  f'{took:.1f} s) | {choice.expected_error:.3%} (mode {choice.worst_mode} at '
                  f'{choice.worst_rate:.4g} rad/s) | {true} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
