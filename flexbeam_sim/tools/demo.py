"""
The main job: the thesis maneuver through the ROS nodes, recorded, then plotted.

    python -m flexbeam_sim.tools.demo [--out DIR] [--real-time-factor K]

1. reproduces the thesis's plots and table (flexbeam_sim.tools.thesis);
2. starts the `sim` node recording to DIR/thesis_run.mcap, and the
   `trajectory` node sending the thesis's 90-degree pulse, planned for the
   model the simulator runs (it asks the simulator for its grid and step)
   so that it leaves the first mode at rest;
3. stops the simulator with SIGINT once the beam has rung for a few
   seconds after the stop, which closes the recording;
4. reads the recording back and plots what happened, with the exact modal
   solution of the same pulse beside it.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from flexbeam_sim.bag.reader import read_messages
from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.tools import thesis
import numpy as np

GRID_POINTS = 20
TIME_STEP = 1e-3
AFTER_STOP = 3.0        # seconds of free vibration to watch


def _ros_env() -> dict:
    env = dict(os.environ)
    # a domain of its own, on this machine only: the demo must not meet other graphs
    env.setdefault('ROS_DOMAIN_ID', str(50 + os.getpid() % 50))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def run_nodes(bag: Path, rtf: float, log=print) -> None:
    env = _ros_env()
    if bag.exists():
        bag.unlink()
    sim = subprocess.Popen(
        [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args',
         '-p', f'grid_points:={GRID_POINTS}', '-p', f'time_step:={TIME_STEP}',
         '-p', f'real_time_factor:={rtf}', '-p', 'publish_rate:=200.0', '-p', f'record:={bag}'],
        env=env)
    try:
        log('started sim; sending the thesis maneuver with the trajectory node ...')
        # the trajectory node asks the simulator for its model and plans for it
        trajectory = subprocess.run(
            [sys.executable, '-m', 'flexbeam_sim.nodes.trajectory_node', '--ros-args',
             '-p', 'wait_timeout:=30.0'],
            env=env, timeout=120)
        if trajectory.returncode != 0:
            raise RuntimeError(f'trajectory node failed (exit {trajectory.returncode})')
        duration = 5.0 + AFTER_STOP
        for second in range(int(math.ceil(duration / rtf))):
            log(f'  simulating: {second * rtf:4.1f} / {duration:.1f} s', end='\r')
            time.sleep(1.0)
            if sim.poll() is not None:
                raise RuntimeError(f'sim exited early (exit {sim.returncode})')
        log('')
    finally:
        if sim.poll() is None:
            sim.send_signal(signal.SIGINT)
            try:
                sim.wait(timeout=20)
            except subprocess.TimeoutExpired:
                sim.kill()


def _series(bag: Path):
    tip, torque, t_joint, rate, angle = [], [], [], [], []
    for topic, _, stamp, msg in read_messages(bag):
        t = stamp * 1e-9
        if topic.endswith('tip/deflection'):
            tip.append((t, msg.data))
        elif topic.endswith('hub/torque'):
            torque.append((t, msg.data))
        elif topic.endswith('joint_states'):
            t_joint.append(t)
            rate.append(msg.velocity[0])
            angle.append(msg.position[0])
    return np.array(tip), np.array(torque), np.array(t_joint), np.array(rate), np.array(angle)


def plot(bag: Path, out_dir: Path, log=print) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    tip, torque, t_joint, rate, angle = _series(bag)
    if len(tip) == 0 or len(t_joint) == 0:
        raise RuntimeError(f'{bag}: no tip deflection or joint states recorded')
    moving = np.flatnonzero(np.abs(rate) > 1e-9)
    start, stop = t_joint[moving[0]], t_joint[moving[-1]]
    dt_pub = np.median(np.diff(t_joint))
    te = stop - start + dt_pub
    peak_rate = float(np.max(np.abs(rate)))
    beam = load_beam(default_beam_file())
    nd = beam.nondimensional()
    scale = beam.time_scale
    t0 = start - dt_pub            # the rate is published after the first step
    exact_t = np.linspace(0.0, tip[-1, 0] - t0, 4000)
    exact = methods.exact_solution(nd, rectangular_pulse(peak_rate * scale, te / scale),
                                   exact_t[-1] / scale, n_modes=60,
                                   time_step=(exact_t[1] - exact_t[0]) / scale)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(t_joint - t0, rate, lw=1)
    title = (f'Thesis maneuver through the ROS nodes: {math.degrees(angle[-1]):.1f} deg '
             f'in {te:.3f} s')
    axes[0].set(ylabel='hub rate (rad/s)', title=title)
    axes[1].plot(tip[:, 0] - t0, tip[:, 1] * 1e3, lw=1, label='sim node (recorded)')
    axes[1].plot(exact.t * scale, exact.tip_deflection * beam.length * 1e3, lw=0.8, color='k',
                 alpha=0.6, label='exact modal solution')
    axes[1].legend(fontsize=8)
    axes[1].set(ylabel='tip deflection (mm)')
    axes[2].plot(torque[:, 0] - t0, torque[:, 1], lw=0.8)
    axes[2].set(ylabel='hub torque (N m)', xlabel='time since the pulse started (s)')
    for ax in axes:
        ax.axvline(te, color='grey', ls=':', lw=1)
    fig.tight_layout()
    path = out_dir / 'thesis_run.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    after = tip[:, 0] - t0 > te + 0.2
    log(f'recorded {len(tip)} tip samples; pulse {te:.4f} s at {peak_rate:.5f} rad/s; '
        f'peak tip deflection {np.abs(tip[:, 1]).max() * 1e3:.2f} mm; '
        f'largest tip deflection after the stop {np.abs(tip[after, 1]).max() * 1e3:.3f} mm '
        f'(modes 2 and up ring; mode 1 is cancelled)')
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('out/main'), help='output folder')
    parser.add_argument('--real-time-factor', type=float, default=2.0,
                        help='how much faster than the wall clock the simulator runs')
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    thesis.run(args.out / 'thesis')
    bag = (args.out / 'thesis_run.mcap').resolve()
    run_nodes(bag, args.real_time_factor)
    figure = plot(bag, args.out)
    print(f'wrote {bag}')
    print(f'wrote {figure}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
