"""
Steps per second of FlexBeam-v0 beside a MuJoCo Gymnasium environment, each in its own interpreter.

FlexBeam-v0 (sim/gym_env.py, thesis scene, N = 20) at two control rates
(100 Hz: ten model steps per env step; 1 kHz: one), its vector env over
the batch of arms (1000 arms at 100 Hz, in arm-steps), with the bare model
step (plant.Plant) in the same interpreter for the ratio; and MuJoCo's
InvertedPendulum-v5 (one env step = 2 MuJoCo steps of 0.02 s) in the
interpreter given by --mujoco-python, which needs mujoco and gymnasium
(never a dependency of this package):

    python -m venv /tmp/mjvenv && /tmp/mjvenv/bin/pip install mujoco gymnasium==1.4.0
    python -m flexbeam_sim.benchmarks.gym_env --mujoco-python /tmp/mjvenv/bin/python

The two are run in turn, ROUNDS times, best of each kept, so that they
see the same machine load.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

ROUNDS = 3
STEPS = 2000
VECTOR_ARMS, VECTOR_STEPS = 1000, 10

MUJOCO = f"""
import json, time
import gymnasium as gym
env = gym.make('InvertedPendulum-v5')
env.reset(seed=0)
start = time.perf_counter()
for k in range({STEPS}):
    obs, r, term, trunc, _ = env.step(env.action_space.sample())
    if term or trunc:
        env.reset()
print(json.dumps({{'InvertedPendulum-v5': {STEPS} / (time.perf_counter() - start)}}))
"""


def flexbeam_rates() -> dict:
    """Give steps per second of the env at 100 Hz and 1 kHz and of the bare model step."""
    import gymnasium
    from flexbeam_sim.model.plant import Plant
    from flexbeam_sim.model.scene import load_scene
    from flexbeam_sim.sim import gym_env
    import numpy as np
    rates = {}
    for control_rate in (100.0, 1000.0):
        env = gymnasium.make(gym_env.ENV_ID, control_rate=control_rate, episode_time=1e6)
        env.reset(seed=0)
        jump = 0.1 * min(env.unwrapped.rate_jump, env.unwrapped.action_limit)
        actions = [np.array([jump * math.sin(0.01 * k)]) for k in range(STEPS)]
        start = time.perf_counter()
        for action in actions:
            if any(env.step(action)[2:4]):
                env.reset()
        rates[f'FlexBeam-v0 at {control_rate:g} Hz'] = STEPS / (time.perf_counter() - start)
    vector = gym_env.FlexBeamVectorEnv(VECTOR_ARMS, episode_time=1e6)
    vector.reset(seed=0)
    jump = 0.1 * min(vector.single.rate_jump, vector.single.action_limit)
    start = time.perf_counter()
    for k in range(VECTOR_STEPS):
        vector.step(np.full(VECTOR_ARMS, jump * math.sin(0.01 * k)))
    rates[f'FlexBeamVectorEnv, {VECTOR_ARMS} arms, 100 Hz (arm-steps)'] = \
        VECTOR_STEPS * VECTOR_ARMS / (time.perf_counter() - start)
    plant = Plant(load_scene('scenes/thesis.yaml'), 20, 1e-3)
    start = time.perf_counter()
    for k in range(STEPS):
        plant.step_velocity(0.1 * math.sin(0.01 * k))
    rates['bare model step (1 ms)'] = STEPS / (time.perf_counter() - start)
    return rates


def run(python: str, code: str) -> dict:
    result = subprocess.run([python, '-c', code], capture_output=True, text=True,
                            timeout=300, env=os.environ.copy())
    if result.returncode != 0:
        raise SystemExit(f'{python} failed:\n{result.stderr}')
    return json.loads(result.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--mujoco-python', default='/tmp/mjvenv/bin/python')
    parser.add_argument('--only-flexbeam', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.only_flexbeam:
        print(json.dumps(flexbeam_rates()))
        return 0
    ours = ('import sys; from flexbeam_sim.benchmarks.gym_env import main; '
            "sys.exit(main(['--only-flexbeam']))")
    best = {}
    for _ in range(ROUNDS):
        for python, code in ((sys.executable, ours), (args.mujoco_python, MUJOCO)):
            for name, rate in run(python, code).items():
                best[name] = max(best.get(name, 0.0), rate)
    print(f'{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; best of {ROUNDS}')
    reference = best['InvertedPendulum-v5']
    for name, rate in best.items():
        print(f'{name:52s} {rate:10.4g} steps/s  ({rate / reference:5.2f} x InvertedPendulum-v5)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
