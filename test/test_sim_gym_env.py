"""
The Gymnasium environment (sim/gym_env.py): Gymnasium's own checker, seeding, the episode's ends.

Skipped, saying why, where the optional `gym` extra is not installed; CI
installs it (.ci/requirements.txt).
"""
import importlib
import math

import numpy as np
import pytest

gymnasium = pytest.importorskip('gymnasium', reason='the gym extra: pip install gymnasium')
# imported only once gymnasium is known to be there; an error in it fails, never skips
gym_env = importlib.import_module('flexbeam_sim.sim.gym_env')
env_checker = importlib.import_module('gymnasium.utils.env_checker')


def make(scene='scenes/thesis.yaml', **kwargs):
    return gymnasium.make(gym_env.ENV_ID, scene=scene, **kwargs)


@pytest.mark.parametrize('scene', ['thesis', 'noisy_sensors', 'payload'])
def test_gymnasiums_checker_passes(scene):
    env = make(f'scenes/{scene}.yaml')
    env_checker.check_env(env.unwrapped, skip_render_check=True)


def test_the_action_is_the_scenes_drive():
    assert make().unwrapped.drive == 'velocity'
    assert make('scenes/payload.yaml').unwrapped.drive == 'torque'


def episode(env, seed, steps=60, scale=0.2):
    """Give the observations and rewards of one episode under a fixed sine of actions."""
    obs, _ = env.reset(seed=seed)
    limit = env.unwrapped.action_limit
    rows = [obs]
    rewards = []
    for k in range(steps):
        obs, reward, terminated, truncated, _ = env.step(
            np.array([scale * limit * math.sin(0.2 * k)]))
        rows.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(rows), np.array(rewards)


def test_a_seed_reproduces_an_episode_even_after_others():
    env = make('scenes/noisy_sensors.yaml')
    first = episode(env, 11)
    episode(env, 12)
    again = episode(env, 11)
    other = episode(make('scenes/noisy_sensors.yaml'), 11)
    for a, b in zip(first, again):
        assert np.array_equal(a, b)
    for a, b in zip(first, other):
        assert np.array_equal(a, b)


def test_another_seed_draws_another_target_and_other_noise():
    env = make('scenes/noisy_sensors.yaml', target_range=(0.3, 0.3))
    one, two = episode(env, 1)[0], episode(env, 2)[0]
    assert one[0, 3] == two[0, 3] == 0.3
    assert not np.array_equal(one[:, 2], two[:, 2])    # the gauge's noise differs
    free = make(target_range=(0.2, 0.8))
    assert free.reset(seed=1)[0][3] != free.reset(seed=2)[0][3]


def test_the_reward_is_the_documented_one():
    env = make(target_range=(0.5, 0.5))
    env.reset(seed=0)
    action = 0.2     # rad/s, inside the rate jump (not clipped)
    _, reward, _, _, info = env.step(np.array([action]))
    u = env.unwrapped
    expected = -(((info['true_hub_angle'] - 0.5) / 0.1) ** 2
                 + (info['true_tip_deflection'] / 1e-3) ** 2
                 + 0.01 * (action / u.action_limit) ** 2) * u.period
    assert reward == pytest.approx(expected, rel=1e-12)
    assert info['true_tip_deflection'] != 0.0


def test_leaving_the_validity_limit_terminates_with_the_penalty():
    # bang-bang torque against the tip's motion pumps the first mode up
    env = make('scenes/payload.yaml', control_rate=200.0)
    obs, _ = env.reset(seed=0)
    limit, previous = env.unwrapped.action_limit, 0.0
    for _ in range(800):
        push = -limit if obs[2] >= previous else limit
        previous = obs[2]
        obs, reward, terminated, truncated, info = env.step(np.array([push]))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert 'validity' in info['fault'] and reward <= -100.0


def test_an_episode_is_truncated_at_its_time():
    env = make(episode_time=0.5, control_rate=20.0)
    env.reset(seed=0)
    ends = [env.step(np.array([0.0]))[3] for _ in range(10)]
    assert ends == [False] * 9 + [True]


def test_a_rate_jump_the_node_would_refuse_is_clipped():
    env = make()
    env.reset(seed=0)
    u = env.unwrapped
    assert math.isfinite(u.rate_jump) and u.rate_jump < u.action_limit
    obs, *_ = env.step(np.array([u.action_limit]))
    assert 0.0 < u.sim.engine.plant.hub_rate <= u.rate_jump


def test_the_lqr_policy_turns_the_arm_through_the_env():
    """planning/lqr.py's law as a policy: torque drive, the target from the observation."""
    lqr = importlib.import_module('flexbeam_sim.planning.lqr')
    scene = importlib.import_module('flexbeam_sim.model.scene')
    env = make(drive='torque', control_rate=1000.0, episode_time=6.0, target_range=(0.5, 0.5))
    policy = lqr.LQRLaw(scene.load_scene('scenes/thesis.yaml'), 1e-3, 0.5, duration=2.0)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        done = terminated or truncated
    assert truncated and not terminated
    assert abs(info['true_hub_angle'] - 0.5) < 1e-3 and abs(info['true_tip_deflection']) < 1e-3


@pytest.mark.parametrize('bad, match', [
    ({'drive': 'position'}, 'drive'),
    ({'target_range': (1.0, 0.0)}, 'target_range'), ({'episode_time': 0.0}, 'episode_time'),
    ({'render_mode': 'human'}, 'render')])
def test_bad_arguments_are_refused_by_name(bad, match):
    with pytest.raises(ValueError, match=match):
        gym_env.FlexBeamEnv(**bad)


@pytest.mark.parametrize('scene, drive', [('thesis', None), ('thesis', 'torque'),
                                          ('payload', None)])
def test_the_vector_env_equals_single_envs_to_round_off(scene, drive):
    """The vector env (the batch of arms) against FlexBeam-v0 envs given the same actions."""
    targets = np.array([0.3, 0.5, 0.7])
    vector = gym_env.FlexBeamVectorEnv(3, f'scenes/{scene}.yaml', drive=drive)
    singles = [make(f'scenes/{scene}.yaml', drive=drive) for _ in targets]
    obs, _ = vector.reset(seed=0, options={'targets': targets})
    for env, target in zip(singles, targets):
        env.reset(seed=0, options={'target': target})
    limit = singles[0].unwrapped.action_limit
    rng = np.random.default_rng(5)
    worst = 0.0
    for k in range(150):
        actions = 0.05 * limit * np.sin(0.02 * k + rng.uniform(0, 0.3, 3))
        obs, rewards, terminated, truncated, _ = vector.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr, _ = env.step(np.array([actions[i]]))
            assert (te, tr) == (terminated[i], truncated[i])
            scale = np.maximum(np.abs(o), 1e-3)
            worst = max(worst, float(np.max(np.abs(obs[i] - o) / scale)))
            assert r == pytest.approx(rewards[i], rel=1e-6, abs=1e-12)
        assert not (terminated.any() or truncated.any())
    assert worst < 1e-7
    assert np.max(np.abs(obs[:, 2])) > 1e-4        # the beams vibrate


def test_the_vector_env_resets_an_ended_arm_at_the_next_step():
    vector = gym_env.FlexBeamVectorEnv(2, episode_time=0.05, control_rate=100.0)
    vector.reset(seed=1)
    ends = [vector.step(np.array([0.1, 0.1]))[3] for _ in range(5)]
    assert ends[4].tolist() == [True, True]
    obs, rewards, *_ = vector.step(np.array([0.1, 0.1]))
    assert np.all(obs[:, :3] == 0.0) and np.all(rewards == 0.0)


def test_the_vector_env_refuses_a_scene_with_sensors():
    with pytest.raises(ValueError, match='sensors'):
        gym_env.FlexBeamVectorEnv(2, 'scenes/noisy_sensors.yaml')


def test_make_vec_builds_the_vector_env():
    envs = gymnasium.make_vec(gym_env.ENV_ID, num_envs=4, vectorization_mode='vector_entry_point')
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 4)
