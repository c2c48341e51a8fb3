"""
Print how the error and the energy drift behave on fine grids (docs/numerics.md, fine grids).

    OPENBLAS_NUM_THREADS=1 python -m flexbeam_sim.benchmarks.fine_grid [--fraction F] [N ...]

The thesis pulse at the node's step (1 ms) against the exact modal
solution, over F times te (default 0.3): the largest tip error relative to
the peak, for Hermite in double and (from hermite.EXTENDED_FROM elements)
with its extended-precision held steps, and for fd-staggered up to its cap;
then the energy drift of a free beam released from its first mode over 400
steps, and the held step's cost, extended against double (a ratio measured
in one run).  Short runs: the machine is shared.
"""
import argparse
import dataclasses
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.hermite import HermiteModel
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_response
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.transition import drive_profile
from flexbeam_sim.paths import config_dir
import numpy as np


def _in_double(model):
    return dataclasses.replace(model, _extended=None) if model.extended_precision else model


def pulse_errors(beam, grids, fraction):
    nd = beam.nondimensional()
    modes = ModalBeam.build(nd, 60)
    te = cancelling_final_time(modes.frequency[0], math.pi / 2, 6)
    rate = (math.pi / 2) / te
    profile = rectangular_pulse(rate, te)
    h = 1e-3 / beam.time_scale
    steps = int(round(fraction * te / h))
    exact = pulse_response(modes, rate, te, np.arange(steps + 1) * h).tip_deflection
    print(f'## thesis pulse, 1 ms, over {fraction:g} te: largest tip error / peak')
    print('| N | hermite, double | hermite, as built | fd-staggered |')
    print('|---|---|---|---|')
    for n in grids:
        cells = []
        built = methods.compile_model(nd, n, h, 'hermite')
        for model in (_in_double(built), built):
            run = drive_profile(model, profile, steps)
            cells.append(f'{methods.relative_error(run.tip, exact)[0]:.3%}')
        if built.extended_precision:
            cells[1] += ' (extended)'
        if methods.grid_refusal('fd-staggered', n) is None:
            fd = methods.compile_model(nd, n, h, 'fd-staggered')
            error = methods.relative_error(drive_profile(fd, profile, steps).tip, exact)[0]
            cells.append(f'{error:.3%}')
        else:
            cells.append('refused')
        print(f'| {n} | ' + ' | '.join(cells) + ' |', flush=True)


def energy_drifts(beam, grids, steps=400):
    nd = beam.nondimensional()
    h = 1e-3 / beam.time_scale
    b = 1.8751040687119611
    e = (math.cosh(b) + math.cos(b)) / (math.sinh(b) + math.sin(b))
    print(f'## free beam from its first mode, {steps} steps of 1 ms: largest |E/E0 - 1|')
    print('| N | hermite, double | hermite, as built |')
    print('|---|---|---|')
    for n in grids:
        built = HermiteModel.build(nd, n, h)
        cells = []
        for model in (_in_double(built), built):
            state = model.initial_state()
            x = b * model.grid.position
            state.v[model.deflection_index] = 0.025 * (np.cosh(x) - np.cos(x)
                                                       - e * (np.sinh(x) - np.sin(x)))
            state.v[model.slope_index] = 0.025 * b * (np.sinh(x) + np.sin(x)
                                                      - e * (np.cosh(x) - np.cos(x)))
            start, drift = model.energy(state), 0.0
            for _ in range(steps):
                model.step_angle(state, 0.0)
                drift = max(drift, abs(model.energy(state) / start - 1.0))
            cells.append(f'{drift:.1e}')
        print(f'| {n} | ' + ' | '.join(cells) + ' |', flush=True)


def step_costs(beam, grids, steps=200):
    """Wall time per held step, double against extended, in the same run (ratios only)."""
    import time
    nd = beam.nondimensional()
    h = 1e-3 / beam.time_scale
    print(f'## held step cost, extended / double ({steps} steps each, the machine shared)')
    print('| N | ratio |')
    print('|---|---|')
    for n in grids:
        built = HermiteModel.build(nd, n, h)
        if not built.extended_precision:
            continue
        spent = []
        for model in (_in_double(built), built):
            state = model.initial_state()
            model.step_angle(state, 1e-4)
            started = time.perf_counter()
            for j in range(steps):
                model.step_angle(state, 1e-4 * (j + 2))
            spent.append(time.perf_counter() - started)
        print(f'| {n} | {spent[1] / spent[0]:.2f} |', flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--fraction', type=float, default=0.3)
    parser.add_argument('grids', nargs='*', type=int,
                        default=[20, 100, 250, 500, 1000, 1250, 2000])
    args = parser.parse_args(argv)
    beam = load_scene(config_dir() / 'scenes' / 'thesis.yaml').beam
    pulse_errors(beam, args.grids, args.fraction)
    energy_drifts(beam, args.grids)
    step_costs(beam, args.grids)


if __name__ == '__main__':
    main()
