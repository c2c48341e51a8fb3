"""
LQR with an observer against PD and ZVD shaping: python -m flexbeam_sim.tools.controllers.

The thesis maneuver (the hub turned by pi/2) in the thesis and noisy_sensors
scenes, in process (sim/simulator.py at a 1 kHz control rate), on the
nominal beam and on beams whose every frequency is 10 % higher or lower
(the bending stiffness scaled by (1 +- 0.1)^2) while each controller stays
designed for the nominal one:

- pd: nodes/pd_controller.py's PDLaw with its default gains, a step to the
  target, torque drive;
- zvd: the ZVD-shaped velocity maneuver planned for the nominal beam
  (planning/planner.py), the velocity drive sampled every period;
- lqr: planning/lqr.py's LQRLaw designed on the nominal scene's reduced
  modal model with the design the node and the env policy use
  (design_for), tracking a quintic reference of LQR_DURATION s (shorter
  than the ZVD maneuver), torque drive.

The controllers see the measured outputs; the figures are of the true
state: residual tip vibration (largest |tip| after the ZVD maneuver's end),
settling time to 1 mm (the last time |tip| is above it), peak hub torque
(what the motor delivered), the hub angle's final error and the largest
|tip| over the run.  Prints the table (docs/controllers.md holds it) and
writes controllers.csv (the same figures) and controllers.png (the time
histories of every scene and frequency error) into --out (default
docs/controllers/); then the stability of the LQR's loop on the reduced
model of each beam (`stability`).
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
import tempfile

from flexbeam_sim.model.params import read_yaml
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.scene import resolve_scene
from flexbeam_sim.nodes.pd_controller import PARAMETERS as PD_PARAMETERS
from flexbeam_sim.nodes.pd_controller import PDLaw
from flexbeam_sim.planning import planner
from flexbeam_sim.planning.lqr import closed_loop
from flexbeam_sim.planning.lqr import LQRLaw
from flexbeam_sim.planning.lqr import reduced_model
from flexbeam_sim.sim.simulator import Simulator
import numpy as np
import yaml

ANGLE = math.pi / 2
PERIOD = 1e-3
RUN_TIME = 10.0            # s
SETTLED = 1e-3             # m
SCENES = ('thesis', 'noisy_sensors')
ERRORS = (0.0, 0.1, -0.1)
CONTROLLERS = ('pd', 'zvd', 'lqr')
LQR_DURATION = 3.0         # s, the LQR's reference maneuver
FIGURES = ('residual_mm', 'settle_s', 'peak_torque_mNm', 'angle_error_mrad', 'peak_tip_mm')


def scene_with_error(name: str, error: float, folder: Path) -> str:
    """Write the scene with every frequency (1 + error) times the nominal; give its path."""
    path = resolve_scene(f'scenes/{name}.yaml')
    if error == 0.0:
        return str(path)
    data = read_yaml(path, 'scene file')
    beam_file = data.pop('beam_file', None)
    if beam_file is not None:
        data.update(read_yaml(path.parent / beam_file, 'beam file'))
    data['beam'] = dict(data['beam'])
    data['beam']['youngs_modulus'] = float(data['beam']['youngs_modulus']) * (1.0 + error) ** 2
    target = folder / f'{name}_{error:+.2f}.yaml'
    target.write_text(yaml.safe_dump(data))
    return str(target)


def zvd_plan(scene) -> planner.Plan:
    model = planner.PlanningModel(scene.beam, 20, time_step=PERIOD)
    return planner.plan_maneuver(model, ANGLE, shape='zvd')


def run(controller: str, scene_path: str, nominal, plan, run_time: float = RUN_TIME) -> dict:
    """Run one controller on one scene; give its time histories (true state)."""
    sim = Simulator(scene=scene_path, publish_rate=1.0 / PERIOD)
    obs = sim.reset()
    pd_defaults = {name: default for name, (default, _) in PD_PARAMETERS.items()}
    pd = PDLaw(**{**pd_defaults, 'target_angle': ANGLE})
    lqr = LQRLaw(nominal, PERIOD, ANGLE, LQR_DURATION)
    steps = round(run_time / PERIOD)
    rows = np.zeros((steps, 4))
    for k in range(steps):
        if controller == 'pd':
            obs = sim.step(torque=pd.torque(obs.hub_angle, obs.hub_rate, obs.tip_deflection))
        elif controller == 'lqr':
            obs = sim.step(torque=lqr.torque(obs.hub_angle, obs.tip_deflection))
        else:
            t = k * PERIOD
            obs = sim.step(velocity=(plan.profile.angle(t + PERIOD) - plan.profile.angle(t))
                           / PERIOD)
        if obs.fault is not None:
            raise RuntimeError(f'{controller} on {scene_path}: {obs.fault}')
        rows[k] = ((k + 1) * PERIOD, obs.truth.hub_angle, obs.truth.tip_deflection,
                   obs.hub_torque)
    return {'t': rows[:, 0], 'angle': rows[:, 1], 'tip': rows[:, 2], 'torque': rows[:, 3]}


def figures(history: dict, maneuver_end: float) -> dict:
    tip = np.abs(history['tip'])
    after = history['t'] >= maneuver_end
    above = np.nonzero(tip > SETTLED)[0]
    settle = history['t'][above[-1]] if len(above) else 0.0
    return {'residual_mm': 1e3 * float(tip[after].max()),
            'settle_s': float(settle) if settle < history['t'][-1] else math.inf,
            'peak_torque_mNm': 1e3 * float(np.max(np.abs(history['torque']))),
            'angle_error_mrad': 1e3 * float(abs(history['angle'][-1] - ANGLE)),
            'peak_tip_mm': 1e3 * float(tip.max())}


def pd_loop(plant) -> np.ndarray:
    """Give PDLaw's loop with its default gains on `plant`, measured every period, unclipped."""
    gains = {name: default for name, (default, _) in PD_PARAMETERS.items()}
    n = len(plant.ad) // 2
    feedback = -gains['tip_gain'] * plant.c[1]
    feedback[0] += gains['kp']
    feedback[n] += gains['kd']
    return plant.ad - np.outer(plant.bd[:, 0], feedback)


def stability(scenes=SCENES, plant_modes=(4, 8)) -> list[tuple]:
    """
    Give the LQR's loop on the reduced model of each beam: (scene, error, modes, radius, tau, pd).

    The spectral radius of closed_loop per control period, on the design's
    modes and on `plant_modes` (with the modes the design leaves out), and
    the slowest time constant, s (negative where the loop grows: its
    e-folding time); then PD's spectral radius on the same plant.
    """
    rows = []
    for scene in scenes:
        nominal = load_scene(f'scenes/{scene}.yaml')
        law = LQRLaw(nominal, PERIOD, ANGLE, LQR_DURATION)
        for error in sorted(ERRORS):
            for modes in (law.design.modes, *plant_modes):
                plant = reduced_model(nominal, PERIOD, modes, frequency_factor=1.0 + error)
                loop = closed_loop(plant, law)
                radius = float(np.max(np.abs(np.linalg.eigvals(loop)))) ** (1.0 / law.sample_steps)
                tau = -PERIOD / math.log(radius) if radius != 1.0 else math.inf
                pd = float(np.max(np.abs(np.linalg.eigvals(pd_loop(plant)))))
                rows.append((scene, error, modes, radius, tau, pd))
    return rows


def stability_table(rows) -> str:
    lines = ['| scene | frequency error | plant modes | spectral radius per period '
             "| slowest time constant, s | PD's spectral radius |",
             '|---|---:|---:|---:|---:|---:|']
    for scene, error, modes, radius, tau, pd in rows:
        shown = 'marginal' if math.isinf(tau) else f'{tau:.2f}' if tau > 0 \
            else f'grows, e-folding in {-tau:.0f} s'
        lines.append(f'| {scene} | {error:+.0%} | {modes} | {radius:.6f} | {shown} | {pd:.6f} |')
    return '\n'.join(lines)


def table(results) -> str:
    lines = ['| scene | frequency error | controller | residual tip after the maneuver, mm '
             '| settling to 1 mm, s | peak torque, mN m | final angle error, mrad '
             '| peak tip, mm |',
             '|---|---:|---|---:|---:|---:|---:|---:|']
    for (scene, error, controller), f in results.items():
        settle = 'not in 10 s' if math.isinf(f['settle_s']) else f"{f['settle_s']:.2f}"
        lines.append(f"| {scene} | {error:+.0%} | {controller} | {f['residual_mm']:.3f} | "
                     f"{settle} | {f['peak_torque_mNm']:.2f} | {f['angle_error_mrad']:.2f} | "
                     f"{f['peak_tip_mm']:.1f} |")
    return '\n'.join(lines)


def plot(histories, maneuver_end: float, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rows = ('hub angle, rad', 'tip deflection, mm', 'tip, mm (zoom)', 'hub torque, mN m')
    errors = sorted(ERRORS)
    fig, axes = plt.subplots(len(rows) * len(SCENES), len(errors), figsize=(14, 20),
                             sharex=True, squeeze=False)
    for block, scene in enumerate(SCENES):
        for column, error in enumerate(errors):
            ax = [axes[block * len(rows) + row][column] for row in range(len(rows))]
            for controller in CONTROLLERS:
                h = histories[(scene, error, controller)]
                style = {'label': controller, 'lw': 0.6 if controller == 'zvd' else 1.5,
                         'zorder': 1 if controller == 'zvd' else 2}
                ax[0].plot(h['t'], h['angle'], **style)
                ax[1].plot(h['t'], 1e3 * h['tip'], **style)
                ax[2].plot(h['t'], 1e3 * h['tip'], **style)
                ax[3].plot(h['t'], 1e3 * h['torque'], **style)
            ax[0].set_title(f'{scene}, frequencies {error:+.0%}')
            ax[1].set_ylim(-65.0, 65.0)
            ax[2].set_ylim(-3.0, 3.0)       # the residual vibration
            ax[3].set_ylim(-20.0, 20.0)     # ZVD's torque impulses go off the scale
            for axis, label in zip(ax, rows):
                axis.axvline(maneuver_end, color='grey', lw=0.5)
                if column == 0:
                    axis.set_ylabel(label)
            for level in (-1.0, 1.0):
                ax[2].axhline(level, color='grey', lw=0.5, ls=':')
    for axis in axes[-1]:
        axis.set_xlabel('time, s')
    axes[0][0].legend()
    fig.suptitle('the thesis maneuver (pi/2), each controller designed for the nominal beam: '
                 'PD, open-loop ZVD, LQR with its observer (true state)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def hold(seconds: float) -> None:
    """Print the LQR's largest |tip|, mm, in every 10 s of a run of `seconds`."""
    with tempfile.TemporaryDirectory() as folder:
        for scene in SCENES:
            nominal = load_scene(f'scenes/{scene}.yaml')
            for error in ERRORS:
                tip = np.abs(run('lqr', scene_with_error(scene, error, Path(folder)), nominal,
                                 None, seconds)['tip'])
                blocks = [1e3 * tip[k:k + round(10.0 / PERIOD)].max()
                          for k in range(0, len(tip), round(10.0 / PERIOD))]
                print(f'{scene} {error:+.0%}: largest |tip| per 10 s, mm:',
                      ' '.join(f'{b:.3f}' for b in blocks), flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path('docs/controllers'))
    parser.add_argument('--hold', type=float, default=0.0, metavar='SECONDS',
                        help='instead: run the LQR this long in each scene and beam and '
                             'print the largest |tip| of every 10 s (a slowly growing loop)')
    args = parser.parse_args(argv)
    if args.hold > 0.0:
        hold(args.hold)
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    results, histories = {}, {}
    with tempfile.TemporaryDirectory() as folder:
        for scene in SCENES:
            nominal = load_scene(f'scenes/{scene}.yaml')
            plan = zvd_plan(nominal)
            for error in ERRORS:
                path = scene_with_error(scene, error, Path(folder))
                for controller in CONTROLLERS:
                    history = run(controller, path, nominal, plan)
                    results[(scene, error, controller)] = figures(history, plan.duration)
                    histories[(scene, error, controller)] = history
                    print(scene, f'{error:+.0%}', controller, results[(scene, error, controller)],
                          flush=True)
    text = table(results)
    with open(args.out / 'controllers.csv', 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['scene', 'frequency_error', 'controller', *FIGURES])
        for (scene, error, controller), values in results.items():
            writer.writerow([scene, error, controller, *(values[name] for name in FIGURES)])
    plot(histories, plan.duration, args.out / 'controllers.png')
    print(text)
    print()
    print(stability_table(stability()))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
