"""
The identification run of docs/identify.md.

    python -m flexbeam_sim.tools.identify_demo OUT_DIR

Records two maneuvers of the Quanser rotary flexible link with its figures
off by 10-20 % (bag/simulated.py), fits the shipped scene to the first and
validates on the second.
"""
from pathlib import Path
import sys
import time

from flexbeam_sim.bag.simulated import QUANSER
from flexbeam_sim.bag.simulated import quanser_truth
from flexbeam_sim.bag.simulated import record


def main(argv=None) -> int:
    from flexbeam_sim.tools.identify import identify_files
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else 'out/identify')
    out.mkdir(parents=True, exist_ok=True)
    truth = quanser_truth()
    fit = record(out / 'rotflex_fit.mcap', truth, [
        ('torque', 0.1, 0.05), ('torque', 0.25, -0.05), ('torque', 0.4, 0.0)], 2.5,
        scene_name=QUANSER)
    check = record(out / 'rotflex_check.mcap', truth, [
        ('torque', 0.1, -0.03), ('torque', 0.3, 0.03), ('torque', 0.5, 0.0)], 2.5,
        scene_name=QUANSER)
    began = time.monotonic()
    result = identify_files([fit], QUANSER, out / 'rotflex_fitted.yaml', validate=[check])
    print(f'fitted in {time.monotonic() - began:.1f} s; {result.evaluations} simulations')
    true_values = {'youngs_modulus': truth.beam.youngs_modulus, 'density': truth.beam.density,
                   'hub_inertia': truth.beam.hub_inertia,
                   'friction_viscous': truth.hub_friction.viscous,
                   'tip_bias': truth.sensors.tip_deflection.bias}
    for e in result.estimates:
        shown = f'{e.interval[0]:.6g} to {e.interval[1]:.6g}' if e.interval else e.note
        true = f'  true {true_values[e.name]:.6g}' if e.name in true_values else ''
        print(f'{e.name:<18} {e.value:.6g} [{shown}]{true}')
    print(f"first frequency (hub held): start {result.frequencies['start']:.6g} Hz, fitted "
          f"{result.frequencies['fitted']:.6g} Hz")
    return 0


if __name__ == '__main__':
    sys.exit(main())
