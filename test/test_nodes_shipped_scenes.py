"""
Every shipped scene (config/scenes/*.yaml) starts, runs a maneuver and is swapped at run time.

Over real rclpy: each is started, runs a maneuver, is swapped away and back again.
Issue 28.1: `scene:=scenes/rigid.yaml` killed the node within a second (the held rate's
product of a model with no beam unknowns), at start-up and as a run-time change alike.
"""
from pathlib import Path

import pytest
from ros_harness import stamp_s
from std_msgs.msg import Float64

SCENES = sorted(p.name for p in (Path(__file__).resolve().parents[1] / 'config' / 'scenes')
                .glob('*.yaml'))
RATE = 0.1      # rad/s: within every shipped scene's derived limits and rate-jump bound
HOLD = 0.3      # s of simulation time the hub is held at RATE


def running_scene(sim) -> str:
    return Path(sim.node.engine.plant.scene.source).name


def maneuver(sim):
    """Turn the hub at RATE for HOLD s and stop it; the node must step, publish and stay valid."""
    start = sim.joint_states[-1]
    t0, angle0 = stamp_s(start), start.position[0]
    for rate, until in ((RATE, t0 + HOLD), (0.0, t0 + HOLD + 0.1)):
        accepted = int(sim.value('drive', 'accepted commands'))
        sim.cmd_velocity.publish(Float64(data=rate))
        sim.wait_value('drive', 'accepted commands', lambda v, n=accepted: int(v) > n)
        sim.run_until(round(until, 6))
    turned = sim.joint_states[-1].position[0] - angle0
    # a motor model lags its command, no scene turns further than it was told
    assert 0.5 * RATE * HOLD < turned < 1.2 * RATE * HOLD, turned
    sim.wait_value('model', 'validity', lambda v: v == 'valid')
    assert int(sim.value('drive', 'refused commands')) == 0, sim.value('drive', 'last refusal')


def swap(sim, scene):
    """Change `scene` at run time and step on until the rebuilt model runs."""
    (result,) = sim.set_params(scene=f'scenes/{scene}')
    assert result.successful, result.reason
    t = stamp_s(sim.joint_states[-1])
    steps = 0
    while running_scene(sim) != scene:
        steps += 1
        assert steps < 50, f'the node never swapped {scene} in'
        t = round(t + 0.05, 6)
        sim.run_until(t)
    sim.run_until(round(t + 0.05, 6))    # and steps on it


@pytest.mark.parametrize('scene', SCENES)
def test_a_shipped_scene_starts_runs_and_is_swapped_to_and_from(make_sim, scene):
    other = 'rigid.yaml' if scene == 'thesis.yaml' else 'thesis.yaml'
    sim = make_sim(scene=f'scenes/{scene}', publish_rate=100.0)
    sim.run_until(0.05)
    assert running_scene(sim) == scene
    maneuver(sim)
    swap(sim, other)        # away from it
    maneuver(sim)
    swap(sim, scene)        # and to it at run time
    maneuver(sim)
