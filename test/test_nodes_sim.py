"""
The `sim` node over real rclpy and DDS: commands in, topics out.

The harness (ros_harness.py, fixture `make_sim`) gives each test its own
context, domain and namespace, and runs the node paused at HOLD while a
command is delivered, so each run is deterministic: results are compared
with the plant stepped directly.
"""
import math
from pathlib import Path
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.sim.description import DEFAULT_SEGMENTS
from flexbeam_sim.sim.description import joint_names
from flexbeam_sim.sim.schedule import UNWATCHED_STEPS
import numpy as np
from pulses import pulse
import pytest
from ros_harness import HOLD
from ros_harness import stamp_ns
from ros_harness import stamp_s
from ros_harness import trajectory
from ros_harness import unique_namespace
from ros_harness import wait_for
from std_msgs.msg import Float64
from visualization_msgs.msg import Marker
import yaml

REPO = Path(__file__).resolve().parents[1]
BEAM_FILE = REPO / 'config' / 'beam_thesis.yaml'
BEAM = load_beam(BEAM_FILE)
DT = 1e-3


def plant_at_hold(beam=BEAM, **kw):
    """Build a plant that has rested through the steps the node takes before the command."""
    plant = Plant(beam, **kw)
    for _ in range(int(round(HOLD / plant.time_step))):
        plant.step_velocity(0.0)
    return plant


# ---------------------------------------------------------------------------------
def test_velocity_command_turns_hub_and_bends_beam(make_sim):
    sim = make_sim(publish_rate=1000.0)
    sim.cmd_velocity.publish(Float64(data=0.3))
    sim.wait_commands(accepted=1)
    assert sim.value('drive', 'mode') == 'velocity'
    last = sim.run_until(1.0)

    plant = plant_at_hold()
    for _ in range(990):
        plant.step_velocity(0.3)
    # the hub first, then the beam's joints (their values: test_nodes_description.py)
    assert tuple(last.name) == joint_names(DEFAULT_SEGMENTS)
    assert last.position[0] == pytest.approx(0.3 * (1.0 - HOLD), abs=1e-12)
    assert last.velocity[0] == pytest.approx(0.3, abs=1e-9)
    assert last.effort[0] == pytest.approx(plant.hub_torque, rel=1e-9, abs=1e-15)
    wait_for(lambda: len(sim.tips) >= 990, what='tip messages')
    assert sim.tips[-1] == pytest.approx(plant.tip_deflection, rel=1e-9)
    assert 0 < abs(sim.tips[-1]) < 0.1 * BEAM.length
    # the jump in rate is a one-step impulse: the hub torque shows it
    jolt = plant_at_hold()
    jolt.step_velocity(0.3)
    assert max(sim.torques) == pytest.approx(jolt.hub_torque, rel=1e-9)
    assert max(sim.torques) > 10 * np.median(np.abs(sim.torques))

    # the marker draws the hub radius and the deformed beam, rotated by the hub angle
    def marker_at_one_second():
        return sim.marker if sim.marker and stamp_s(sim.marker) >= 1.0 - 1e-9 else None

    marker = wait_for(marker_at_one_second,
                      what='marker at t = 1')
    assert marker.header.frame_id == 'world' and marker.type == Marker.LINE_STRIP
    x, v = plant.beam_shape()
    assert len(marker.points) == len(x) + 1
    assert (marker.points[0].x, marker.points[0].y) == (0.0, 0.0)
    tip = marker.points[-1]
    r = BEAM.hub_radius + BEAM.length
    assert math.hypot(tip.x, tip.y) == pytest.approx(math.hypot(r, v[-1]), rel=1e-9)
    expected_angle = last.position[0] + math.atan2(v[-1], r)
    assert math.atan2(tip.y, tip.x) == pytest.approx(expected_angle, abs=1e-9)

    # running on its own clock: /clock is published, monotonic, and stamps follow it
    times = [c.clock.sec + c.clock.nanosec * 1e-9 for c in sim.clocks]
    assert times and all(b >= a for a, b in zip(times, times[1:]))
    assert times[-1] == pytest.approx(1.0)


def test_with_only_clock_taken_each_instant_is_published_once_at_its_step(make_sim):
    # /clock reads no state, so it cuts no batch: the node takes long products
    # and publishes the instants they passed after them (sim/schedule.py)
    sim = make_sim(publish_rate=100.0, clock_rate=300.0)
    for sub in list(sim.probe.subscriptions):
        if sub.topic_name not in ('/clock', '/diagnostics'):
            sim.probe.destroy_subscription(sub)
    wait_for(lambda: not any(sim.node.listeners[t] for t in ('joint_states', 'tip/deflection',
                                                             'hub/torque', 'beam/marker')),
             what='the state subscribers gone')
    engine, calls = sim.node.engine, []
    advance = engine.advance
    engine.advance = lambda steps: calls.append(steps) or advance(steps)    # counted
    (result,) = sim.set_params(stop_time=1.0)
    assert result.successful, result.reason
    wait_for(lambda: sim.clocks and sim.clocks[-1].clock.sec == 1, what='/clock at t = 1')
    stamps = [c.clock.sec * 10 ** 9 + c.clock.nanosec for c in sim.clocks]
    late = [ns for ns in stamps if ns > 2 * HOLD * 1e9]
    # instant k / 300 s goes out at the first 1 ms step at or after it, once
    expected = [math.ceil(10 * k / 3 - 1e-9) * 10 ** 6 for k in range(7, 301)]
    assert late == expected
    assert sum(calls) == 990 and len(calls) <= 990 // UNWATCHED_STEPS + 2


def test_trajectory_pulse_has_exact_edges_then_holds(make_sim):
    rate, end = 0.3, 0.5
    sim = make_sim(publish_rate=100.0)
    sim.trajectory.publish(pulse((0.0, end), (rate, 0.0)))     # as the trajectory node sends it
    sim.wait_commands(accepted=1)
    assert sim.value('drive', 'mode') == 'trajectory'
    last = sim.run_until(1.0)
    assert last.position[0] == pytest.approx(rate * end, abs=1e-12)
    assert last.velocity[0] == pytest.approx(0.0, abs=1e-9)
    sim.wait_value('drive', 'mode', lambda m: m == 'velocity',
                   what='velocity hold after the trajectory')

    delay = 0.5e-9      # each edge's pair of points straddles it (planning/edges.py)
    profile = VelocitySteps((HOLD + delay, HOLD + end + delay), (rate, 0.0))
    plant = plant_at_hold()
    for k in range(11, 1001):
        plant.step_angle(profile.angle(k * DT))
    assert sim.tips[-1] == pytest.approx(plant.tip_deflection, rel=1e-9)


# FD time-centres both drives alike; the Hermite model's held rate jumps at a
# step's start where a held torque spreads over the step: O(dt) apart
@pytest.mark.parametrize('method,angle_tol,tip_tol', [('fd-staggered', 1e-4, 1e-4),
                                                      ('hermite', 5e-3, 2e-2)])
def test_torque_mode_reproduces_the_velocity_mode(make_sim, method, angle_tol, tip_tol):
    # Run a pulse in velocity mode, take the hub torque it needed at every
    # step, drive the hub with that torque: the motion must come back.
    rate, end, total = 0.3, 0.3, 0.5
    sim = make_sim(publish_rate=1000.0, method=method, tapped=True)
    sim.trajectory.publish(pulse((0.0, end), (rate, 0.0)))
    sim.wait_commands(accepted=1)
    sim.run_until(total)

    def tips_by_stamp():
        # A tip message has no stamp: the tap saw each one sent since start-up with its
        # stamp (the first state may go out before it). In order, reliable: they have all
        # come when the last ones received are those sent.
        sent = sim.published_messages('tip/deflection', Float64)
        received = sim.tips[-len(sent):] if sent else None
        if received != [msg.data for _, msg in sent] or sent[-1][0] < round(total * 1e9):
            return None
        return {stamp: value for (stamp, _), value in zip(sent, received)}
    tip_at = wait_for(tips_by_stamp, what='all tip messages')
    states = [m for m in sim.joint_states if stamp_s(m) > HOLD + 1e-9]
    steps = [round(stamp_s(m) / DT) for m in states]
    assert steps == list(range(steps[0], steps[0] + len(steps))), 'lost joint_states'
    assert steps[0] == round(HOLD / DT) + 1 and steps[-1] == round(total / DT)
    angle = np.array([m.position[0] for m in states])
    effort = np.array([m.effort[0] for m in states])     # torque over the step that ended there
    tips = np.array([tip_at[stamp_ns(m)] for m in states])

    plant = plant_at_hold(method=method)
    replay_angle, replay_tip = [], []
    for torque in effort:
        plant.step_torque(torque)
        replay_angle.append(plant.hub_angle)
        replay_tip.append(plant.tip_deflection)
    replay_angle, replay_tip = np.array(replay_angle), np.array(replay_tip)
    assert np.max(np.abs(replay_angle - angle)) < angle_tol * rate * end
    assert np.max(np.abs(replay_tip - tips)) < tip_tol * np.max(np.abs(tips))
    assert abs(replay_angle[-1] - rate * end) < angle_tol * rate * end


def test_light_hub_in_torque_mode_stays_bounded(make_sim, tmp_path):
    # A hub 1000 times lighter than the thesis's, at a step ten times the
    # thesis's: an explicit hub-beam coupling blows up here.
    data = yaml.safe_load(BEAM_FILE.read_text())
    data['hub']['inertia'] /= 1000.0
    scene = tmp_path / 'light_hub.yaml'
    scene.write_text(yaml.safe_dump(data))
    dt, torque, total = 1e-2, 2e-3, 5.0
    sim = make_sim(scene=str(scene), time_step=dt, publish_rate=100.0, stop_time=0.02)
    sim.cmd_torque.publish(Float64(data=torque))
    sim.wait_commands(accepted=1)
    assert sim.value('drive', 'mode') == 'torque'
    last = sim.run_until(total)
    sim.wait_value('clock', 'simulation time (s)', lambda v: float(v) >= total - 1e-9)
    assert sim.status('model').level == DiagnosticStatus.OK

    wait_for(lambda: len(sim.tips) >= 490, what='tip messages')
    assert all(math.isfinite(t) and abs(t) < 0.02 * BEAM.length for t in sim.tips)
    light = load_beam(scene)
    # the arm turns like a rigid body of the whole inertia, the beam only ripples
    rigid = 0.5 * torque / light.rigid_inertia * (total - 0.02) ** 2
    assert last.position[0] == pytest.approx(rigid, rel=0.02)
    plant = Plant(light, time_step=dt)
    plant.step_velocity(0.0)
    plant.step_velocity(0.0)
    for _ in range(498):
        plant.step_torque(torque)
    assert last.position[0] == pytest.approx(plant.hub_angle, rel=1e-9)
    assert sim.tips[-1] == pytest.approx(plant.tip_deflection, rel=1e-9)


def test_bad_commands_are_refused_counted_and_leave_the_state(make_sim):
    sim = make_sim(publish_rate=100.0)
    for value in (math.nan, math.inf, -math.inf, 10.5):
        sim.cmd_velocity.publish(Float64(data=value))
    for value in (math.nan, -math.inf, 11.0):
        sim.cmd_torque.publish(Float64(data=value))
    bad_trajectories = [
        trajectory([0.0, 1.0], velocities=[0.3, 0.0], joint='elbow'),
        trajectory([0.5, 0.2], velocities=[0.3, 0.0]),
        trajectory([0.0, 1.0], velocities=[math.nan, 0.0]),
        trajectory([0.0, 1.0], velocities=[20.0, 0.0]),
        trajectory([0.0, 1.0], positions=[0.5, 1.0]),          # jumps from 0 at time 0
        trajectory([0.01, 1.0], positions=[1.0, 1.0]),         # 100 rad/s
        trajectory([]),
    ]
    for msg in bad_trajectories:
        sim.trajectory.publish(msg)
    refused = 4 + 3 + len(bad_trajectories)
    sim.wait_commands(accepted=0, refused=refused)
    assert sim.status('drive').level == DiagnosticStatus.WARN
    assert sim.value('drive', 'last refusal')
    assert sim.value('drive', 'mode') == 'velocity'
    last = sim.run_until(0.5)
    assert (last.position[0], last.velocity[0], last.effort[0]) == (0.0, 0.0, 0.0)
    assert sim.tips[-1] == 0.0


def test_command_timeout_falls_back_to_rest(make_sim):
    sim = make_sim(publish_rate=100.0, command_timeout=0.2)
    sim.cmd_velocity.publish(Float64(data=0.3))
    sim.wait_commands(accepted=1)
    last = sim.run_until(1.0)
    assert last.velocity[0] == 0.0
    assert last.position[0] == pytest.approx(0.3 * 0.2, abs=0.3 * DT * 1.01)
    sim.wait_value('drive', 'command timeouts', lambda v: v == '1')
    assert 'timed out' in sim.status('drive').message


def test_run_time_parameter_refusals_say_why_and_rebuild_carries_state(make_sim):
    sim = make_sim(publish_rate=100.0)
    refusals = {
        'grid_points': (2, 'grid_points'),
        'time_step': (-1.0, 'time_step'),
        'real_time_factor': (math.nan, 'real_time_factor'),
        'method': ('bogus', 'fd-ghost'),
        'scene': ('/no/such/scene.yaml', '/no/such/scene.yaml'),
        'record': ('/tmp/x.mcap', 'start-up'),
        'frame_id': ('', 'frame_id'),
    }
    for name, (value, says) in refusals.items():
        (result,) = sim.set_params(**{name: value})
        assert not result.successful, name
        assert says in result.reason, (name, result.reason)
    (ok,) = sim.set_params(grid_points=21)
    assert ok.successful, ok.reason
    (result,) = sim.set_params(method='thesis')      # Simpson's rule needs an even N
    assert not result.successful and 'even' in result.reason, result.reason
    assert sim.node.get_parameter('method').value == 'hermite'

    sim.cmd_velocity.publish(Float64(data=0.3))
    sim.wait_commands(accepted=1)
    before = sim.run_until(0.5)
    sim.wait_value('clock', 'simulation time (s)', lambda v: float(v) >= 0.5 - 1e-9)
    tip_before = float(sim.value('model', 'tip deflection (m)'))
    (ok,) = sim.set_params(grid_points=40, time_step=5e-4)[:1]
    assert ok.successful
    sim.wait_value('clock', 'grid points', lambda v: v == '40')
    sim.wait_value('clock', 'time step (s)', lambda v: float(v) == 5e-4)
    # deflection interpolated onto the new grid: the beam keeps its shape
    assert float(sim.value('model', 'tip deflection (m)')) == pytest.approx(tip_before, rel=0.05)
    assert float(sim.value('model', 'hub rate (rad/s)')) == pytest.approx(0.3, rel=1e-9)
    after = sim.run_until(1.0)
    assert after.position[0] - before.position[0] == pytest.approx(0.3 * 0.5, abs=1e-9)
    assert after.velocity[0] == pytest.approx(0.3, abs=1e-9)
    assert abs(sim.tips[-1]) < 2 * abs(tip_before)


def test_leaving_validity_stops_the_model_until_reset(make_sim):
    # explicit limits: the derived ones would refuse the jolt
    sim = make_sim(publish_rate=100.0, stop_time=0.0, max_velocity=10.0, max_torque=10.0)
    sim.cmd_velocity.publish(Float64(data=5.0))     # a jolt that bends the beam beyond 10 % of L
    wait_for(lambda: sim.status('model').level == DiagnosticStatus.ERROR, what='model fault')
    assert 'reset' in sim.status('model').message
    sim.cmd_velocity.publish(Float64(data=0.1))
    sim.wait_commands(accepted=1, refused=1)
    # the model is stopped: what it publishes is the last valid state, frozen
    frozen = [m for m in sim.joint_states if m.velocity[0] == sim.joint_states[-1].velocity[0]]
    assert len({(m.position[0], m.velocity[0]) for m in frozen}) == 1
    assert all(abs(t) <= 0.1 * BEAM.length for t in sim.tips), 'published a state beyond validity'

    response = sim.reset()
    assert response.success and 'cleared' in response.message
    wait_for(lambda: sim.status('model').level == DiagnosticStatus.OK, what='model valid again')
    # the reset state goes out at once, so it may share its stamp with the frozen state
    # published just before it in the same control period: read them in arrival order
    last_frozen = max(i for i, m in enumerate(sim.joint_states) if m in frozen)
    first = next(i for i, m in enumerate(sim.joint_states)
                 if i > last_frozen and m.position[0] == 0.0)

    def after_reset():
        return sim.joint_states[first:]
    wait_for(lambda: len(after_reset()) > 5, what='joint_states after reset')
    after = after_reset()
    # back at rest at angle 0, and the clock ran on from where it stopped
    assert after[0].position[0] == 0.0
    assert all(m.velocity[0] == 0.0 for m in after)
    stamps = [stamp_s(m) for m in sim.joint_states]
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), 'the clock went back'
    assert all(stamp_s(b) > stamp_s(a) for a, b in zip(after, after[1:]))


def test_a_stopped_model_keeps_publishing_its_frozen_state_and_clock(make_sim):
    # what a real driver does: the clock and the outputs go on, diagnostics say why
    sim = make_sim(publish_rate=100.0, marker_rate=20.0, stop_time=0.0, max_velocity=10.0,
                   max_torque=10.0)
    sim.cmd_velocity.publish(Float64(data=5.0))     # a jolt that bends the beam beyond 10 % of L
    wait_for(lambda: sim.status('model').level == DiagnosticStatus.ERROR, what='model fault')
    assert 'exceeds the 10% validity limit' in sim.status('model').message
    seen = len(sim.joint_states), len(sim.tips), len(sim.clocks), len(sim.markers)
    wait_for(lambda: len(sim.joint_states) > seen[0] + 20 and len(sim.tips) > seen[1] + 20
             and len(sim.clocks) > seen[2] + 20 and len(sim.markers) > seen[3] + 4,
             what='joint_states, tip/deflection, /clock and the marker while stopped')
    held = sim.joint_states[seen[0]:]
    assert len({(m.position[0], m.velocity[0], m.effort[0]) for m in held}) == 1
    assert len(set(sim.tips[seen[1]:])) == 1
    assert all(abs(t) <= 0.1 * BEAM.length for t in sim.tips), 'published a state beyond validity'
    stamps = [stamp_s(m) for m in held]
    assert all(b - a == pytest.approx(0.01, abs=1e-9) for a, b in zip(stamps, stamps[1:]))
    assert [tuple((p.x, p.y) for p in m.points) for m in sim.markers[seen[3]:]].count(
        tuple((p.x, p.y) for p in sim.markers[-1].points)) == len(sim.markers) - seen[3]
    assert sim.status('model').level == DiagnosticStatus.ERROR


def test_real_time_pacing_does_not_run_ahead(make_sim):
    # Only bounds that hold on any machine: the model may fall behind the
    # wall clock on a loaded machine, but it must never run ahead of it.
    started = time.monotonic()      # elapsed wall time: never stepped by NTP
    sim = make_sim(real_time_factor=1.0, stop_time=0.0, publish_rate=50.0, diagnostics_period=0.1)
    first = float(sim.value('clock', 'simulation time (s)'))
    sim_time = wait_for(lambda: max(0.0, float(sim.value('clock', 'simulation time (s)')) - first),
                        what='simulation time advancing')
    assert first + sim_time <= time.monotonic() - started + 0.05
    assert float(sim.value('clock', 'requested real-time factor')) == 1.0
    assert float(sim.value('clock', 'achieved real-time factor')) >= 0.0
    # on the wall clock: stamps are wall time, and /clock carries the same stamps
    wait_for(lambda: sim.joint_states and sim.clocks, what='joint_states and /clock')
    assert abs(stamp_s(sim.joint_states[-1]) - time.time()) < 5.0     # epoch stamps
    clock_times = {c.clock.sec + c.clock.nanosec * 1e-9 for c in list(sim.clocks)}
    assert stamp_s(sim.joint_states[0]) in clock_times


def test_params_file_is_read(ros):
    context, _ = ros
    node = SimNode(context=context, namespace=unique_namespace(),
                   cli_args=['--ros-args', '--params-file', str(REPO / 'config' / 'sim.yaml')])
    expected = yaml.safe_load((REPO / 'config' / 'sim.yaml').read_text())['/**']['ros__parameters']
    for name, value in expected.items():
        assert node.get_parameter(name).value == value, name
    node.destroy_node()


@pytest.mark.parametrize('args, says', [
    (['-p', 'grid_points:=2'], 'grid_points'),
    (['-p', 'scene:=/no/such/scene.yaml'], '/no/such/scene.yaml'),
    (['-p', 'method:=thesis', '-p', 'grid_points:=21'], 'even'),
    # a misspelt name is named (and ignored) before the start-up fails on the bad method
    (['-p', 'gird_points:=30', '-p', 'method:=bogus'],
     'ignoring unknown parameter(s): gird_points'),
])
def test_invalid_start_up_parameters_exit_non_zero(args, says):
    result = subprocess.run(
        [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args', *args],
        capture_output=True, text=True, timeout=60, cwd=REPO)
    assert result.returncode != 0
    assert says in result.stderr, result.stderr
