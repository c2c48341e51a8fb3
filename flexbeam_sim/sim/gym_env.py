"""
A Gymnasium environment on the in-process simulator: `flexbeam_sim/FlexBeam-v0`.

Importing this module registers the id (Gymnasium is the optional `gym`
extra, `pip install flexbeam_sim[gym]`, and this module is the only one
that imports it):

    import gymnasium as gym
    import flexbeam_sim.sim.gym_env  # noqa: F401  (registers the id)
    env = gym.make('flexbeam_sim/FlexBeam-v0', scene='scenes/noisy_sensors.yaml')

or in one call, `gym.make('flexbeam_sim.sim.gym_env:flexbeam_sim/FlexBeam-v0')`.

One env step is one control period of `sim.simulator.Simulator`
(1 / control_rate; the model steps at `time_step` inside it), with the
node's drives, effects, sensors, limits and refusals.

Action: the hub torque (N m) or the hub rate (rad/s), per the scene's
`drive` (or the `drive` argument: a torque command drives any scene's hub,
as on the node), one number, within the simulator's limits in force (a derived
`max_velocity` also bounds a rate's jump in one period: an action beyond
it is clipped to it, as the node would refuse it).

Observation: (hub angle rad, hub rate rad/s, tip deflection m, target
angle rad), the first three as measured (the scene's sensors, or the truth
in a scene without them).

Reward per control period, from the true state, with e = angle - target:

    r = -(e / angle_scale)^2 - vibration_weight (tip / tip_scale)^2
        - effort_weight (action / action limit)^2

scaled by the period (so an episode's return does not depend on the
control rate).  angle_scale defaults to 0.1 rad, tip_scale to 1 mm.

Termination: the model left its validity (the tip past 10 % of the beam's
length, or a non-finite state); the step then also gives `fault_penalty`.
Truncation: after `episode_time` s.  `reset(seed=...)` draws the target
angle uniformly from `target_range` and the sensors' noise stream from
the env's generator, so a seed reproduces an episode exactly.
"""
from __future__ import annotations

import math

from flexbeam_sim.sim.engine import SAFE_FRACTION
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.sensors import Sensors
from flexbeam_sim.sim.simulator import Simulator
import gymnasium
from gymnasium import spaces
import numpy as np

ENV_ID = 'flexbeam_sim/FlexBeam-v0'
JUMP_MARGIN = 1.0 - 1e-9     # a clipped rate jump stays inside the engine's bound


class FlexBeamEnv(gymnasium.Env):
    """Turn the hub to a target angle and leave the beam at rest (module docstring)."""

    metadata = {'render_modes': []}

    def __init__(self, scene: str = 'scenes/thesis.yaml', *, control_rate: float = 100.0,
                 episode_time: float = 4.0, target_range=(0.2, 0.8), angle_scale: float = 0.1,
                 tip_scale: float = 1e-3, vibration_weight: float = 1.0,
                 effort_weight: float = 0.01, fault_penalty: float = 100.0,
                 drive: str | None = None, render_mode=None, **settings):
        if render_mode is not None:
            raise ValueError(f'FlexBeam-v0 renders nothing, got render_mode={render_mode!r}')
        low, high = (float(v) for v in target_range)
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f'target_range must be (low, high) with low <= high, '
                             f'got {target_range!r}')
        if not (math.isfinite(episode_time) and episode_time > 0):
            raise ValueError(f'episode_time must be positive, got {episode_time!r}')
        self.sim = Simulator(scene=scene, publish_rate=float(control_rate), **settings)
        engine = self.sim.engine
        if drive not in (None, 'velocity', TORQUE):
            raise ValueError(f"drive must be None (the scene's), 'velocity' or 'torque', "
                             f'got {drive!r}')
        self.drive = drive or engine.plant.scene.drive
        limit = engine.limits.max_torque if self.drive == TORQUE else engine.limits.max_velocity
        self.action_limit = float(limit)
        self.rate_jump = SAFE_FRACTION * engine.physics.rate_jump \
            if self.drive != TORQUE and engine.derived.velocity_derived else math.inf
        self.period = 1.0 / float(control_rate)
        self.max_steps = max(1, round(episode_time * float(control_rate)))
        self.target_range = (low, high)
        self.weights = (float(angle_scale), float(tip_scale), float(vibration_weight),
                        float(effort_weight), float(fault_penalty))
        self.action_space = spaces.Box(-self.action_limit, self.action_limit, (1,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (4,), np.float64)
        self.target = low
        self.steps = 0

    def _observe(self, obs) -> np.ndarray:
        return np.array([obs.hub_angle, obs.hub_rate, obs.tip_deflection, self.target])

    def _info(self, obs) -> dict:
        return {'time': self.steps * self.period, 'fault': obs.fault,
                'true_hub_angle': obs.truth.hub_angle, 'true_hub_rate': obs.truth.hub_rate,
                'true_tip_deflection': obs.truth.tip_deflection, 'hub_torque': obs.hub_torque}

    def reset(self, *, seed=None, options=None):
        """Start an episode: arm at rest at 0, a new target (options={'target': rad} sets it)."""
        super().reset(seed=seed)
        low, high = self.target_range
        self.target = float(self.np_random.uniform(low, high))
        if options and 'target' in options:
            self.target = float(options['target'])
        obs = self.sim.reset()
        engine = self.sim.engine
        if engine.sensors is not None:
            # a noise stream of the episode's own, from the env's generator
            scene = engine.plant.scene
            engine.sensors = Sensors(scene.sensors, engine.plant.time_step,
                                     int(self.np_random.integers(2 ** 63 - 1)), scene.source)
            engine.sensors.restart(engine.plant, engine.steps, engine.time)
            obs = self.sim.observation()
        self.steps = 0
        return self._observe(obs), self._info(obs)

    def step(self, action):
        value = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0],
                              -self.action_limit, self.action_limit))
        if self.drive != TORQUE:
            jump, previous = self.rate_jump * JUMP_MARGIN, self.sim.engine.plant.hub_rate
            value = min(max(value, previous - jump), previous + jump)
            obs = self.sim.step(velocity=value)
        else:
            obs = self.sim.step(torque=value)
        self.steps += 1
        angle_scale, tip_scale, vibration, effort, penalty = self.weights
        truth = obs.truth
        terminated = obs.fault is not None
        cost = ((truth.hub_angle - self.target) / angle_scale) ** 2 \
            + vibration * (truth.tip_deflection / tip_scale) ** 2 \
            + effort * (value / self.action_limit) ** 2
        reward = -cost * self.period - (penalty if terminated else 0.0)
        if not math.isfinite(reward):
            reward = -penalty
        truncated = not terminated and self.steps >= self.max_steps
        return self._observe(obs), float(reward), terminated, truncated, self._info(obs)


class FlexBeamVectorEnv(gymnasium.vector.VectorEnv):
    """
    `num_envs` FlexBeam-v0 arms stepped at once by model/batch.py: the same task, vectorized.

    The arguments are FlexBeam-v0's (the simulator settings only
    `grid_points` and `time_step`).  The batch reads the true state, so a
    scene with sensors is refused, as are the scenes the batch refuses.  An
    arm whose episode ended is reset at the next step (that step's action
    for it is ignored, its reward 0: Gymnasium's next-step autoreset).
    """

    metadata = {'autoreset_mode': gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, scene: str = 'scenes/thesis.yaml', *,
                 control_rate: float = 100.0, episode_time: float = 4.0,
                 target_range=(0.2, 0.8), angle_scale: float = 0.1, tip_scale: float = 1e-3,
                 vibration_weight: float = 1.0, effort_weight: float = 0.01,
                 fault_penalty: float = 100.0, drive: str | None = None,
                 grid_points: int = 20, time_step: float = 1e-3):
        from flexbeam_sim.model.batch import ArmBatch
        single = FlexBeamEnv(scene, control_rate=control_rate, episode_time=episode_time,
                             target_range=target_range, angle_scale=angle_scale,
                             tip_scale=tip_scale, vibration_weight=vibration_weight,
                             effort_weight=effort_weight, fault_penalty=fault_penalty,
                             drive=drive, grid_points=grid_points, time_step=time_step)
        plant = single.sim.engine.plant
        if plant.scene.sensors is not None:
            raise ValueError(f'{scene}: the vector env reads the true state and cannot '
                             'simulate sensors; use FlexBeam-v0 for a scene with them')
        self.batch = ArmBatch(plant, num_envs)
        self.single = single
        self.num_envs = self.batch.arms
        self.model_steps = max(1, round(single.period / plant.time_step))
        self.single_action_space = single.action_space
        self.single_observation_space = single.observation_space
        self.action_space = gymnasium.vector.utils.batch_space(single.action_space, num_envs)
        self.observation_space = gymnasium.vector.utils.batch_space(
            single.observation_space, num_envs)
        self.targets = np.zeros(num_envs)
        self.steps = np.zeros(num_envs, dtype=int)
        self._ended = np.zeros(num_envs, dtype=bool)

    def _observe(self) -> np.ndarray:
        b = self.batch
        return np.column_stack([b.hub_angle, b.hub_rate, b.tip_deflection, self.targets])

    def _draw(self, arms) -> None:
        low, high = self.single.target_range
        self.targets[arms] = self.np_random.uniform(low, high, size=int(np.count_nonzero(arms)))
        self.batch.reset(arms)
        self.steps[arms] = 0

    def reset(self, *, seed=None, options=None):
        """Start every arm's episode; options={'targets': array} sets the targets."""
        super().reset(seed=seed)
        self.batch.reset()
        self._draw(np.ones(self.num_envs, dtype=bool))
        if options and 'targets' in options:
            self.targets[:] = np.broadcast_to(np.asarray(options['targets'], float),
                                              (self.num_envs,))
        self._ended[:] = False
        return self._observe(), {}

    def step(self, actions):
        s, b = self.single, self.batch
        values = np.clip(np.asarray(actions, dtype=float).reshape(self.num_envs),
                         -s.action_limit, s.action_limit)
        restart = self._ended.copy()
        if restart.any():
            self._draw(restart)
        values = np.where(restart, 0.0, values)
        if s.drive != TORQUE:
            jump, previous = s.rate_jump * JUMP_MARGIN, b.hub_rate
            values = np.minimum(np.maximum(values, previous - jump), previous + jump)
            values = np.where(restart, 0.0, values)
        was_faulted = b.fault.copy()
        for _ in range(self.model_steps):
            if s.drive != TORQUE:
                b.step_velocity(values)
            else:
                b.step_torque(values)
        self.steps += 1
        angle_scale, tip_scale, vibration, effort, penalty = s.weights
        terminated = b.fault & ~was_faulted & ~restart
        cost = ((b.hub_angle - self.targets) / angle_scale) ** 2 \
            + vibration * (b.tip_deflection / tip_scale) ** 2 \
            + effort * (values / s.action_limit) ** 2
        rewards = np.where(terminated, -cost * s.period - penalty, -cost * s.period)
        rewards = np.where(np.isfinite(rewards), rewards, -penalty)
        rewards = np.where(restart, 0.0, rewards)
        truncated = ~terminated & ~restart & (self.steps >= s.max_steps)
        self._ended = terminated | truncated
        return self._observe(), rewards, terminated, truncated, {}


if ENV_ID not in gymnasium.registry or gymnasium.registry[ENV_ID].vector_entry_point is None:
    gymnasium.register(id=ENV_ID, entry_point='flexbeam_sim.sim.gym_env:FlexBeamEnv',
                       vector_entry_point='flexbeam_sim.sim.gym_env:FlexBeamVectorEnv')
