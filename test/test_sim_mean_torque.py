"""hub/torque is the mean over each publish interval (issue 25 item 5)."""
import math

from flexbeam_sim import Simulator
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim.engine import VELOCITY
import oracles
import pytest
from wall_clock import Wall

PERIOD = 0.01       # publish_rate 100 Hz
DT = 1e-3
# (step at which the command takes effect, rate rad/s): jumps off the publish grid
COMMANDS = ((23, 0.3), (61, 0.0), (137, 0.25), (334, -0.1), (455, 0.0))
STEPS = 520


def _run(scene, method='hermite'):
    """Run COMMANDS through a free-running Simulator; give its hub/torque (stamp, value)s."""
    wall = Wall()
    sim = Simulator(scene=scene, clock=wall, real_time_factor=1.0, publish_rate=1 / PERIOD,
                    time_step=DT, method=method, marker_rate=0.0)
    rows = []
    sim.sinks.append(lambda output, ns, values: rows.append((ns, values[0]))
                     if output.name == 'hub/torque' else None)
    sim.start()
    sim.pause(True)
    done = 0
    for step, rate in COMMANDS + ((STEPS, None),):
        sim.grant(step - done)
        wall.now += 1.0
        sim.tick()
        assert sim.engine.clock_step == step
        done = step
        if rate is not None:
            sim.command(VELOCITY, rate)
    return sim, rows


def _per_step_means(scene, method):
    """Give the interval means of a Plant stepped one by one: its steps' torques summed."""
    plant = Plant(load_scene(scene), 20, DT, method)
    rates = dict(COMMANDS)
    rate, summed, means = 0.0, 0.0, []
    per = round(PERIOD / DT)
    for step in range(STEPS):
        rate = rates.get(step, rate)
        plant.step_velocity(rate)
        summed += plant.hub_torque * DT
        if (step + 1) % per == 0:
            means.append(summed / PERIOD)
            summed = 0.0
    return means


def test_a_rate_jump_is_its_impulse_over_the_period_on_a_rigid_arm():
    sim, rows = _run('scenes/rigid.yaml')
    beam = sim.engine.plant.scene.beam
    nd = beam.nondimensional()
    inertia = oracles.rigid_inertia(nd.hub_inertia, nd.hub_radius) \
        * beam.density * beam.area * beam.length ** 3
    expected = [0.0] * (STEPS // 10 + 1)
    previous = 0.0
    for step, rate in COMMANDS:
        expected[step // 10 + 1] += inertia * (rate - previous) / PERIOD
        previous = rate
    assert [ns for ns, _ in rows] == [round(k * PERIOD * 1e9) for k in range(len(expected))]
    got = [value for _, value in rows]
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-12 * inertia)
    assert min(abs(got[step // 10 + 1]) for step, _ in COMMANDS) > 0.0   # every jump is seen


@pytest.mark.parametrize('method', ['hermite', 'hermite-exact', 'fd-staggered', 'fd-ghost',
                                    'thesis'])
def test_the_mean_is_the_steps_torques_summed_through_products_and_plain_steps(method):
    scene = 'scenes/thesis.yaml'
    sim, rows = _run(scene, method)
    assert sim.engine.linear_steps > 100        # held stretches went by products
    means = _per_step_means(scene, method)
    got = [value for _, value in rows[1:]]
    scale = max(abs(m) for m in means)
    assert len(got) == len(means)
    assert max(abs(g - m) for g, m in zip(got, means)) <= 1e-9 * scale
    # the interval holding a jump carries its impulse, far above the held ones'
    for step, _ in COMMANDS:
        assert abs(got[step // 10]) > 0.1 * scale


def test_a_reset_starts_a_new_interval():
    sim, rows = _run('scenes/rigid.yaml')
    sim.reset()
    assert rows[-1][1] == sim.engine.plant.hub_torque == 0.0
    assert math.isfinite(sim.engine.mean_torque())
