"""
The identification runs of docs/identify.md.

    python -m flexbeam_sim.tools.identify_demo OUT_DIR [rotflex] [lab_motor]

Each case records two maneuvers of a changed arm (bag/simulated.py), fits
the start scene to the first and validates on the second (default: both
cases).  rotflex: the Quanser rotary flexible link with its figures off by
10-20 %, torque steps.  lab_motor: the lab drive's arm (a velocity loop
tuned on the rigid inertia, stick-slip friction) off by 15-25 %, velocity
ramps, on the coarse grid the tests fit it on.
"""
from pathlib import Path
import sys
import time

from flexbeam_sim.bag.simulated import LAB_GRID_POINTS
from flexbeam_sim.bag.simulated import LAB_MOTOR
from flexbeam_sim.bag.simulated import lab_motor_arms
from flexbeam_sim.bag.simulated import lab_motor_ramps
from flexbeam_sim.bag.simulated import QUANSER
from flexbeam_sim.bag.simulated import quanser_truth
from flexbeam_sim.bag.simulated import record
from flexbeam_sim.bag.simulated import velocity_ramp


def rotflex(out: Path):
    truth = quanser_truth()
    fit = record(out / 'rotflex_fit.mcap', truth, [
        ('torque', 0.1, 0.05), ('torque', 0.25, -0.05), ('torque', 0.4, 0.0)], 2.5,
        scene_name=QUANSER)
    check = record(out / 'rotflex_check.mcap', truth, [
        ('torque', 0.1, -0.03), ('torque', 0.3, 0.03), ('torque', 0.5, 0.0)], 2.5,
        scene_name=QUANSER)
    return QUANSER, truth, fit, check, None


def lab_motor(out: Path):
    from flexbeam_sim.identify.fit import Options
    start, truth = lab_motor_arms()
    fit = record(out / 'lab_motor_fit.mcap', truth, lab_motor_ramps(), 3.0,
                 scene_name=LAB_MOTOR, grid_points=LAB_GRID_POINTS)
    check = record(out / 'lab_motor_check.mcap', truth,
                   velocity_ramp(-0.2, ramp=0.15, hold=0.25, steps=10), 3.0,
                   scene_name=LAB_MOTOR, grid_points=LAB_GRID_POINTS)
    return start, truth, fit, check, Options(fit_delay=False)


CASES = {'rotflex': rotflex, 'lab_motor': lab_motor}


def _true_values(truth) -> dict:
    values = {'youngs_modulus': truth.beam.youngs_modulus, 'density': truth.beam.density,
              'hub_inertia': truth.beam.hub_inertia,
              'tip_bias': truth.sensors.tip_deflection.bias,
              'rate_bias': truth.sensors.hub_rate.bias}
    if truth.hub_friction is not None:
        values.update(friction_viscous=truth.hub_friction.viscous,
                      friction_coulomb=truth.hub_friction.coulomb)
    return values


def main(argv=None) -> int:
    from flexbeam_sim.tools.identify import identify_files
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else 'out/identify')
    names = args[1:] or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f'unknown case {unknown[0]!r}; the cases: {", ".join(CASES)}', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        start, truth, fit, check, options = CASES[name](out)
        began = time.monotonic()
        result = identify_files([fit], start, out / f'{name}_fitted.yaml', validate=[check],
                                options=options)
        print(f'{name}: fitted in {time.monotonic() - began:.1f} s; '
              f'{result.evaluations} simulations')
        true_values = _true_values(truth)
        for e in result.estimates:
            shown = f'{e.interval[0]:.6g} to {e.interval[1]:.6g}' if e.interval else e.note
            true = f'  true {true_values[e.name]:.6g}' if e.name in true_values else ''
            print(f'{e.name:<18} {e.value:.6g} [{shown}]{true}')
        print(f"first frequency (hub held): start {result.frequencies['start']:.6g} Hz, fitted "
              f"{result.frequencies['fitted']:.6g} Hz")
    return 0


if __name__ == '__main__':
    sys.exit(main())
