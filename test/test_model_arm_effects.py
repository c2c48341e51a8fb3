"""
Hub friction and the actuator against independent oracles (test/oracles.py).

The rigid scene isolates the hub (its equation is J theta'' = tau), so the
friction and actuator laws meet their closed forms there; the flexible arm
then shows that they act the same way on the bordered hub row.
"""
from dataclasses import replace
import math

from flexbeam_sim.model.actuator import Actuator
from flexbeam_sim.model.actuator import VelocityLoop
from flexbeam_sim.model.hub import HubFriction
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import config_dir
import numpy as np
from oracles import breakaway_rate
from oracles import coulomb_spin_down
from oracles import first_order_lag_delay
from oracles import first_order_step
from oracles import pi_velocity_step
from oracles import saturated_torque
from oracles import viscous_spin_down
import pytest

# hub friction is solved with the hub's own step: on the FD model's bordered hub row
# and in hermite's stage system (a rigid scene is the rigid arm whatever the method)
FD = 'fd-staggered'
FRICTION_METHODS = ['fd-staggered', 'hermite']
RIGID = load_scene('scenes/rigid.yaml')
THESIS = load_scene('scenes/thesis.yaml')
DT = 1e-3


def _spinning(scene, rate, dt=DT, method=FD):
    plant = Plant(replace(scene, drive='torque'), 20, dt, method)
    # hub turning at `rate` (rad/s; the model's rate is per its time unit), beam at rest
    plant.state = plant.model.resumed_state(rate * dt, rate * plant.beam.time_scale, 0.0)
    plant.state.theta_prev = 0.0
    return plant


def _run(plant, command, steps, what='hub_rate'):
    out = np.empty(steps)
    for j in range(steps):
        command(plant, j)
        out[j] = getattr(plant, what)
    return out


# -- friction ------------------------------------------------------------------------

def test_viscous_friction_decays_a_free_hubs_rate_exponentially():
    c, j = 0.004, RIGID.rigid_inertia
    plant = _spinning(replace(RIGID, hub_friction=HubFriction(viscous=c)), 1.0)
    rate = _run(plant, lambda p, k: p.step_torque(0.0), 3000)
    t = np.arange(1, 3001) * DT
    assert np.allclose(rate, viscous_spin_down(1.0, c, j, t), rtol=1e-5)
    # exponential, not linear: the log of the rate falls on a straight line
    slope = np.polyfit(t, np.log(rate), 1)[0]
    assert slope == pytest.approx(-c / j, rel=1e-4)


@pytest.mark.parametrize('rate0', [1.0, -1.0])
def test_coulomb_friction_stops_a_free_hub_linearly_and_holds_it(rate0):
    f, j = 0.005, RIGID.rigid_inertia
    plant = _spinning(replace(RIGID, hub_friction=HubFriction(coulomb=f)), rate0)
    steps = 4000
    rate = _run(plant, lambda p, k: p.step_torque(0.0), steps)
    t = np.arange(1, steps + 1) * DT
    assert np.allclose(rate, coulomb_spin_down(rate0, f, j, t), atol=f / j * DT)
    stop = j * abs(rate0) / f
    assert stop < 0.75 * steps * DT
    after = rate[t > stop + DT]
    assert np.all(after == 0.0)           # at rest exactly: no chatter about zero
    # linear, not exponential: constant decrements while it slides
    sliding = np.diff(rate[t < stop - DT])
    assert np.allclose(sliding, -math.copysign(f / j * DT, rate0), rtol=1e-9)


def test_coulomb_hub_breaks_away_at_the_breakaway_torque():
    fc, fs, j = 0.01, 0.025, RIGID.rigid_inertia
    ramp = 0.05                                 # N m/s
    plant = Plant(replace(RIGID, drive='torque',
                          hub_friction=HubFriction(coulomb=fc, breakaway=fs)), 20, DT, FD)
    steps = 1000
    rate = _run(plant, lambda p, k: p.step_torque(ramp * k * DT), steps)
    torque_at = np.arange(steps) * DT * ramp    # the torque over each step
    moving = np.flatnonzero(rate != 0.0)
    assert torque_at[moving[0]] > fs >= torque_at[moving[0] - 1]
    assert np.all(rate[: moving[0]] == 0.0)
    # the rate of step k is the mean over the step: compare at its middle
    expected = breakaway_rate((np.arange(steps) + 0.5) * DT, ramp, fc, fs, j)
    steepest = (ramp * steps * DT - fc) / j
    assert np.max(np.abs(rate - expected)) < steepest * DT
    assert rate[-1] == pytest.approx(expected[-1], rel=0.01)


@pytest.mark.parametrize('method', FRICTION_METHODS)
def test_a_flexible_arm_stays_exactly_at_rest_below_the_breakaway_torque(method):
    fs = 0.05
    plant = Plant(replace(THESIS, drive='torque',
                          hub_friction=HubFriction(coulomb=0.02, breakaway=fs)), 20, DT, method)
    angles = _run(plant, lambda p, k: p.step_torque(0.9 * fs), 3000, 'hub_angle')
    assert np.all(angles == 0.0)
    assert plant.friction_torque == pytest.approx(-0.9 * fs, rel=1e-9)
    _run(plant, lambda p, k: p.step_torque(1.1 * fs), 50, 'hub_angle')
    assert plant.hub_rate > 0.0 and plant.friction_torque == pytest.approx(-0.02)


@pytest.mark.parametrize('method', FRICTION_METHODS)
def test_friction_slows_the_torque_driven_flexible_arm_as_it_does_the_rigid_one(method):
    c = 0.002
    plain = _spinning(THESIS, 0.5, method=method)
    rubbed = _spinning(replace(THESIS, hub_friction=HubFriction(viscous=c)), 0.5, method=method)
    free = _run(plain, lambda p, k: p.step_torque(0.0), 5000)
    slowed = _run(rubbed, lambda p, k: p.step_torque(0.0), 5000)
    # the friction's work is the energy lost: J dw = -c w dt, on average over the ringing
    lost = plain.energy - rubbed.energy
    assert lost > 0.0
    t = np.arange(1, 5001) * DT
    assert np.mean(slowed[-500:]) / np.mean(free[-500:]) == pytest.approx(
        viscous_spin_down(1.0, c, THESIS.rigid_inertia, t[-250]), rel=0.02)


def test_coulomb_friction_takes_a_hermite_arms_momentum_at_the_sliding_torque():
    # the hub's angular momentum J(x) w + (b + A x).x' changes only by the torques on
    # the hub: with Coulomb friction alone it falls at F while the hub slides (the
    # rigid oracle with unit inertia), then the hub stays exactly at rest, held
    f = 0.003
    plant = _spinning(replace(THESIS, hub_friction=HubFriction(coulomb=f, breakaway=3 * f)),
                      0.5, method='hermite')
    model, scale = plant.model, plant.beam.torque_scale * plant.beam.time_scale
    momentum0 = model.momentum(plant.state.v, plant.state.v_rate, plant.state.rate) * scale
    steps = 4000
    momentum, rate, friction = np.empty(steps), np.empty(steps), np.empty(steps)
    for k in range(steps):
        plant.step_torque(0.0)
        momentum[k] = model.momentum(plant.state.v, plant.state.v_rate, plant.state.rate) * scale
        rate[k], friction[k] = plant.hub_rate, plant.friction_torque
    stop = np.flatnonzero(rate == 0.0)[0]
    t = np.arange(1, steps + 1) * DT
    # to the rounding of the shape-dependent coefficients, far below f DT a step
    assert np.allclose(momentum[:stop], coulomb_spin_down(momentum0, f, 1.0, t[:stop]),
                       rtol=0, atol=1e-8 * momentum0)
    assert np.all(friction[:stop] == -f)
    # the hub stops while the beam still carries some of the momentum, when the FD arm does
    fd = _spinning(replace(THESIS, hub_friction=HubFriction(coulomb=f, breakaway=3 * f)), 0.5)
    fd_rate = _run(fd, lambda p, k: p.step_torque(0.0), steps)
    assert abs(stop - np.flatnonzero(fd_rate == 0.0)[0]) <= 2 and stop * DT < momentum0 / f
    assert np.all(rate[stop:] == 0.0) and np.all(plant.state.v_rate != 0.0)  # the beam rings
    held = np.diff(momentum[stop:]) / DT           # the friction holds the beam's pull
    assert np.allclose(held, friction[stop + 1:], rtol=1e-6, atol=1e-12)
    assert np.all(np.abs(friction[stop:]) <= 3 * f)


# FD's torque is at the step's start level, the central rate: the first step and the
# stopping one see half the rate; hermite's is the mean over the step, at the held rate
HALF_RATE_STEPS = {'fd-staggered': 0.5, 'hermite': None}


@pytest.mark.parametrize('method', FRICTION_METHODS)
def test_velocity_drive_reports_the_friction_in_the_hub_torque(method):
    c, f, rate = 0.01, 0.004, 0.3
    half = HALF_RATE_STEPS[method]
    plain = Plant(THESIS, 20, DT, method)
    rubbed = Plant(replace(THESIS, hub_friction=HubFriction(viscous=c, coulomb=f,
                                                            breakaway=2 * f)), 20, DT, method)
    for k in range(500):
        plain.step_velocity(rate)
        rubbed.step_velocity(rate)
        mean_rate = rate if k or half is None else half * rate
        assert rubbed.hub_torque - plain.hub_torque == pytest.approx(c * mean_rate + f,
                                                                     abs=1e-12)
    assert np.array_equal(rubbed.state.v, plain.state.v)    # the motion is prescribed
    # held at rest, the friction carries the beam's pull up to the breakaway torque
    plain.step_velocity(0.0)
    rubbed.step_velocity(0.0)
    if half is not None:           # the stopping step still slides at half the rate
        assert rubbed.hub_torque - plain.hub_torque == pytest.approx(half * c * rate + f,
                                                                     abs=1e-12)
    for _ in range(2000):
        plain.step_velocity(0.0)
        rubbed.step_velocity(0.0)
        pull = plain.hub_torque
        assert rubbed.hub_torque == pytest.approx(pull - np.clip(pull, -2 * f, 2 * f), abs=1e-12)


# -- actuator ----------------------------------------------------------------------------

def test_torque_limit_clips_the_command():
    limit, j = 0.02, RIGID.rigid_inertia
    plant = Plant(replace(RIGID, drive='torque', actuator=Actuator(torque_limit=limit)), 20, DT)
    commands = np.array([0.01, 0.05, -0.3, 0.02, -0.015])
    for command in commands:
        rate_before = plant.hub_rate
        plant.step_torque(command)
        assert plant.hub_torque == pytest.approx(saturated_torque(command, limit), rel=1e-14)
        assert (plant.hub_rate - rate_before) / DT == pytest.approx(
            saturated_torque(command, limit) / j, rel=1e-9)


@pytest.mark.parametrize('bandwidth', [20.0, 150.0])
def test_torque_bandwidth_step_response_is_the_first_order_lag(bandwidth):
    plant = Plant(replace(THESIS, drive='torque', actuator=Actuator(bandwidth=bandwidth)), 20, DT)
    torque = _run(plant, lambda p, k: p.step_torque(0.01), 200, 'hub_torque')
    t = np.arange(0, 201) * DT
    # a step applies the lag's mean over it: exact for a command held over each step
    mean = 1.0 - np.diff(first_order_lag_delay(t, bandwidth)) / DT
    assert np.allclose(torque, 0.01 * mean, rtol=1e-12, atol=0)
    # the end of each step is the step response
    assert plant.motor.torque == pytest.approx(0.01 * first_order_step(t[-1], bandwidth),
                                               rel=1e-12)


LAB_MOTOR = load_scene('scenes/lab_motor.yaml')


@pytest.mark.parametrize('dt', [1e-4, 5e-4, 1e-3, 2e-3])
def test_the_torque_lag_delays_the_motion_by_its_time_constant(dt):
    # lab_motor's current loop on the rigid arm: the rate under a torque step trails
    # the instant motor's by the lag's delay, at every step and whatever the step
    bandwidth, u = LAB_MOTOR.actuator.bandwidth, 0.01
    steps = int(40 / (2 * math.pi * bandwidth * dt)) + 1      # 40 time constants
    lagged = Plant(replace(RIGID, drive='torque', actuator=Actuator(bandwidth=bandwidth)), 20, dt)
    instant = Plant(replace(RIGID, drive='torque'), 20, dt)
    delay = np.empty(steps)
    for k in range(steps):
        lagged.step_torque(u)
        instant.step_torque(u)
        delay[k] = (instant.hub_rate - lagged.hub_rate) * RIGID.rigid_inertia / u
    t = np.arange(1, steps + 1) * dt
    assert np.allclose(delay, first_order_lag_delay(t, bandwidth), rtol=1e-9, atol=1e-15)
    assert delay[-1] == pytest.approx(1.0 / (2 * math.pi * bandwidth), rel=1e-9)   # 0.398 ms


def test_pi_velocity_loop_step_response_on_the_rigid_arm():
    bandwidth, damping, dt = 2.0, 0.7, 1e-4
    scene = replace(RIGID, actuator=Actuator(velocity_loop=VelocityLoop(bandwidth, damping)))
    plant = Plant(scene, 20, dt, FD)
    steps = 15000
    rate = _run(plant, lambda p, k: p.step_velocity(0.2), steps)
    t = np.arange(1, steps + 1) * dt
    expected = 0.2 * pi_velocity_step(t[::100], bandwidth, damping)
    # the loop acts on the rate of the step behind: first order in w dt
    assert np.max(np.abs(rate[::100] - expected)) < 0.2 * 4 * (2 * math.pi * bandwidth * dt)
    assert rate[-1] == pytest.approx(0.2, rel=1e-3)


def test_pi_velocity_loop_with_a_torque_limit_reaches_the_rate_at_the_limit():
    limit, j = 0.01, RIGID.rigid_inertia
    scene = replace(RIGID, actuator=Actuator(torque_limit=limit,
                                             velocity_loop=VelocityLoop(5.0)))
    plant = Plant(scene, 20, DT, FD)
    torque = _run(plant, lambda p, k: p.step_velocity(1.0), 200, 'hub_torque')
    assert np.all(np.abs(torque) <= limit)
    assert plant.hub_rate == pytest.approx(limit / j * 0.2, rel=0.02)   # accelerating at the limit
    _run(plant, lambda p, k: p.step_velocity(1.0), 3000)
    assert plant.hub_rate == pytest.approx(1.0, rel=1e-2)               # no wind-up overshoot trap


def test_velocity_loop_follows_a_prescribed_angle_by_its_rate():
    scene = replace(RIGID, actuator=Actuator(velocity_loop=VelocityLoop(10.0)))
    plant = Plant(scene, 20, DT, FD)
    for k in range(1, 3001):
        plant.step_angle(0.3 * k * DT)
    assert plant.hub_rate == pytest.approx(0.3, rel=1e-3)
    assert plant.hub_angle == pytest.approx(0.9, abs=0.01)


# -- off costs nothing ---------------------------------------------------------------

def test_an_ideal_scene_steps_the_model_directly():
    plant = Plant(THESIS, 20, DT, FD)
    assert plant.motor is None
    assert 'step_torque' not in vars(plant) and 'step_velocity' not in vars(plant)
    real = Plant(replace(THESIS, hub_friction=HubFriction(viscous=1e-3)), 20, DT, FD)
    assert real.motor is not None and real.model.mass.n == plant.model.mass.n


def test_zero_friction_and_no_limits_reproduce_the_ideal_arm_exactly():
    ideal = _spinning(THESIS, 0.4)
    zero = _spinning(replace(THESIS, hub_friction=HubFriction(), actuator=Actuator()), 0.4)
    for k in range(300):
        ideal.step_torque(0.01 * math.sin(k * 0.01))
        zero.step_torque(0.01 * math.sin(k * 0.01))
    assert zero.hub_angle == pytest.approx(ideal.hub_angle, rel=1e-12)
    assert np.allclose(zero.state.v, ideal.state.v, rtol=1e-10, atol=1e-16)


def test_reset_clears_the_motor_state():
    scene = replace(RIGID, actuator=Actuator(bandwidth=10.0, velocity_loop=VelocityLoop(2.0)))
    plant = Plant(scene, 20, DT, FD)
    for _ in range(100):
        plant.step_velocity(0.5)
    plant.reset()
    assert plant.motor.torque == 0.0 and plant.motor.integral == 0.0


# -- scenes -------------------------------------------------------------------------

def _write(tmp_path, text):
    beam = (config_dir() / 'beam_thesis.yaml').resolve()
    path = tmp_path / 'scene.yaml'
    path.write_text(f'beam_file: {beam}\n' + text)
    return path


@pytest.mark.parametrize('text, named', [
    ('hub_friction: {viscous: -1.0}', 'hub_friction.viscous'),
    ('hub_friction: {coulomb: -0.1}', 'hub_friction.coulomb'),
    ('hub_friction: {coulomb: 0.1, breakaway: 0.05}', 'hub_friction.breakaway'),
    ('hub_friction: {static: 0.1}', 'hub_friction.static'),
    ('hub_friction: 3', 'hub_friction'),
    ('actuator: {torque_limit: 0}', 'actuator.torque_limit'),
    ('actuator: {bandwidth: .nan}', 'actuator.bandwidth'),
    ('actuator: {velocity_loop: {bandwidth: -2}}', 'actuator.velocity_loop.bandwidth'),
    ('actuator: {bandwidth: 10, velocity_loop: {bandwidth: 20}}',
     'actuator.velocity_loop.bandwidth'),
    ('actuator: {velocity_loop: {bandwidth: 2, gain: 3}}', 'actuator.velocity_loop.gain'),
    ('sensors: {rate: 0}', 'sensors.rate'),
    ('sensors: {delay_steps: 1.5}', 'sensors.delay_steps'),
    ('sensors: {delay_steps: 100000000}', 'sensors.delay_steps'),
    ('sensors: {hub_rate: {noise: -0.1}}', 'sensors.hub_rate.noise'),
    ('sensors: {tip_deflection: {bias: .inf}}', 'sensors.tip_deflection.bias'),
    ('sensors: {hub_angle: {counts_per_revolution: 10.5}}',
     'sensors.hub_angle.counts_per_revolution'),
    ('sensors: {torque: {noise: 1}}', 'sensors.torque'),
    ('seed: -3', 'seed'),
])
def test_bad_arm_sections_are_refused_naming_the_field_and_the_file(tmp_path, text, named):
    path = _write(tmp_path, text + '\n')
    with pytest.raises(ParameterError) as err:
        load_scene(path)
    assert named in str(err.value) and str(path) in str(err.value)


def test_arm_sections_load(tmp_path):
    scene = load_scene(_write(tmp_path, (
        'drive: torque\n'
        'hub_friction: {viscous: 0.001, coulomb: 0.02}\n'
        'actuator: {torque_limit: 0.5, bandwidth: 100, velocity_loop: {bandwidth: 5}}\n'
        'sensors: {rate: 200, delay_steps: 3, hub_rate: {noise: 0.01}}\n'
        'seed: 11\n')))
    assert scene.hub_friction == HubFriction(0.001, 0.02, 0.02)    # breakaway defaults to coulomb
    assert scene.actuator == Actuator(0.5, 100.0, VelocityLoop(5.0, 1.0))
    assert scene.sensors.rate == 200.0 and scene.sensors.delay_steps == 3 and scene.seed == 11
    text = scene.describe()
    assert 'hub friction' in text and 'torque limit' in text and 'sensors' in text


@pytest.mark.parametrize('method', [None, FD])
@pytest.mark.parametrize('name', ['lab_motor', 'noisy_sensors'])
def test_the_shipped_real_arm_scenes_load_and_run(name, method):
    scene = load_scene(f'scenes/{name}.yaml')
    plant = Plant(scene, 20, DT) if method is None else Plant(scene, 20, DT, method)
    for _ in range(2000):
        plant.step_velocity(0.3)
    assert plant.validity() is None
    assert plant.hub_rate == pytest.approx(0.3, rel=0.1)
