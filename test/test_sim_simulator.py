"""
The simulator without ROS (sim/simulator.py): the in-process API and the node's tick state machine.

The wall clock of the pacing is the test's own (wall_clock.Wall); outputs are
caught by a sink.  The same Simulator runs inside the `sim` node: the node
tests cover its wiring, test_nodes_simulator.py that both give the same
messages.
"""
import math
from types import SimpleNamespace

from flexbeam_sim import CommandRefused
from flexbeam_sim import Simulator
from flexbeam_sim.sim import outputs
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.simulator import LateCommand
from flexbeam_sim.sim.simulator import SettingsError
import pytest
from wall_clock import Wall

SCENE = 'scenes/thesis.yaml'


def trajectory(times, positions, velocities):
    """Make a JointTrajectory-like object of the hub joint (the engine reads it by field)."""
    return SimpleNamespace(joint_names=['hub'], points=[SimpleNamespace(
        time_from_start=SimpleNamespace(sec=int(t), nanosec=int(round((t % 1) * 1e9))),
        velocities=[v], positions=[p], accelerations=[], effort=[])
        for t, p, v in zip(times, positions, velocities)])


class Sink:
    """Every output the simulator hands out: (topic, stamp ns, values)."""

    def __init__(self, sim):
        self.rows = []
        sim.sinks.append(lambda output, ns, values: self.rows.append((output.name, ns, values)))

    def topic(self, name):
        return [(ns, values) for topic, ns, values in self.rows if topic == name]


def make(wall=None, **settings):
    sim = Simulator(scene=SCENE, clock=wall or Wall(), **settings)
    return sim, Sink(sim)


def test_step_is_one_control_period_and_returns_its_end_state():
    sim, sink = make(publish_rate=100.0, clock_rate=200.0, marker_rate=0.0)
    first = sim.reset()
    assert first.time == 0.0 and first.hub_angle == 0.0 and first.fault is None
    obs = sim.step(velocity=0.2)
    assert obs.time == pytest.approx(0.01)
    assert obs.hub_angle == pytest.approx(0.2 * 0.01, abs=1e-12)
    assert obs.truth.hub_angle == obs.hub_angle     # no sensors in this scene
    assert obs.hub_torque == sim.engine.plant.hub_torque
    # the state outputs at 0 and at the period's end; /clock at its own instants
    assert [ns for ns, _ in sink.topic('joint_states')] == [0, 10_000_000]
    assert [ns for ns, _ in sink.topic('/clock')] == [0, 5_000_000, 10_000_000]
    (_, (angle, rate, torque, _)), = sink.topic('joint_states')[1:]
    assert (angle, rate, torque) == (obs.hub_angle, obs.hub_rate, obs.hub_torque)
    assert sink.topic('truth/joint_states') == []      # only in scenes with sensors
    sim.step()                                          # no command: the drive holds
    assert sim.engine.drive.rate == 0.2 and sim.time == pytest.approx(0.02)


def test_a_refused_command_raises_and_nothing_moves():
    sim, sink = make(max_velocity=1.0)
    sim.reset()
    sim.step(velocity=0.5)
    before, outputs_before = sim.time, len(sink.rows)
    with pytest.raises(CommandRefused, match='exceeds max_velocity'):
        sim.step(velocity=2.0)
    with pytest.raises(CommandRefused, match='not finite'):
        sim.step(torque=math.nan)
    with pytest.raises(ValueError, match='one command at a time'):
        sim.step(velocity=0.1, torque=0.1)
    assert sim.time == before and len(sink.rows) == outputs_before
    assert sim.engine.drive.rate == 0.5 and sim.engine.refused == 2


def test_settings_are_checked_as_the_node_checks_its_parameters():
    with pytest.raises(SettingsError, match='grid_points 3 is outside its range 5'):
        Simulator(scene=SCENE, grid_points=3)
    with pytest.raises(SettingsError, match="unknown setting 'grid_point'"):
        Simulator(scene=SCENE, grid_point=30)
    with pytest.raises(SettingsError, match='publish_rate must be a float'):
        Simulator(scene=SCENE, publish_rate='fast')
    with pytest.raises(SettingsError, match='not found'):
        Simulator(scene='no/such/scene.yaml')
    assert Simulator(scene=SCENE, publish_rate=50).settings['publish_rate'] == 50.0


def test_a_fault_stops_the_model_and_a_reset_clears_it():
    sim, _ = make(max_velocity=10.0, publish_rate=100.0)
    sim.reset()
    obs = sim.step(velocity=5.0)     # a jolt past the validity limit
    for _ in range(20):
        if obs.fault:
            break
        obs = sim.step()
    assert obs.fault and 'validity' in obs.fault
    with pytest.raises(CommandRefused, match='stopped'):
        sim.step(velocity=0.1)
    obs = sim.reset()
    assert obs.fault is None and obs.hub_angle == 0.0 and obs.hub_rate == 0.0


def test_the_tick_paces_against_the_wall_clock_and_stops_at_stop_time():
    wall = Wall()
    sim, sink = make(wall, real_time_factor=2.0, stop_time=0.3, publish_rate=100.0)
    sim.start()
    sim.tick()
    assert sim.time == 0.0
    wall.now += 0.1
    sim.tick()
    assert sim.time == pytest.approx(0.2)        # twice the wall time
    wall.now += 1.0
    sim.tick()
    assert sim.time == pytest.approx(0.3)        # not past stop_time
    assert len(sink.topic('joint_states')) == 31


def test_pause_holds_and_step_grants_steps():
    wall = Wall()
    sim, _ = make(wall, real_time_factor=1.0)
    sim.start()
    assert not sim.grant(5)                     # not paused: ignored
    sim.pause(True)
    wall.now += 1.0
    sim.tick()
    assert sim.time == 0.0 and sim.holding == 'paused (~/pause)'
    assert sim.grant(25)
    wall.now += 1.0
    sim.tick()
    assert sim.time == pytest.approx(0.025)
    sim.pause(False)
    wall.now += 0.1
    sim.tick()
    assert sim.time == pytest.approx(0.125)     # no backlog from the pause


def test_lockstep_waits_for_a_controller_then_one_period_per_command():
    wall = Wall()
    sim, sink = make(wall, lockstep=True, real_time_factor=0.0, publish_rate=100.0)
    sim.tick()
    assert sim.holding == 'lockstep: waiting for a controller' and sink.rows == []
    sim.connect()
    assert sim.holding == 'lockstep: waiting for the next command'
    assert [ns for ns, _ in sink.topic('joint_states')] == [0]
    sim.tick()
    assert sim.time == 0.0
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.01) and sim.awaiting
    sim.command(TRAJECTORY, trajectory([1.0], positions=[0.1], velocities=[0.0]))
    assert sim.time == pytest.approx(0.01), 'a trajectory does not release a period'
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.02)
    assert [ns for ns, _ in sink.topic('joint_states')] == [0, 10_000_000, 20_000_000]


def test_a_rebuilder_passed_in_swaps_between_lockstep_periods():
    built = []

    def build(settings):
        built.append(settings['grid_points'])
        return rebuild.build(settings)
    rebuilder = rebuild.Rebuilder(build=build)
    sim, _ = make(lockstep=True, real_time_factor=0.0, publish_rate=100.0, rebuilder=rebuilder)
    sim.connect()
    sim.command(VELOCITY, 0.1)
    assert sim.check_change({'method': 'nonsense'}).startswith("method 'nonsense' unknown")
    sim.change({'grid_points': 30})
    assert rebuilder.wait(60.0)
    boundary = sim.time
    sim.command(VELOCITY, 0.1)         # the period starts on the new model
    assert built == [30] and sim.engine.plant.grid_points == 30
    assert sim.engine.offset == boundary and sim.time == pytest.approx(boundary + 0.01)


def test_the_outputs_table_names_each_output_once_and_says_where_it_is():
    names = [o.name for o in outputs.OUTPUTS]
    assert len(names) == len(set(names))
    assert {o.rate for o in outputs.OUTPUTS} == {
        outputs.STATE, outputs.MARKER, outputs.CLOCK, outputs.DIAGNOSTICS}
    with_sensors = {o.name for o in outputs.OUTPUTS if o.scenes == outputs.WITH_SENSORS}
    assert with_sensors == {'truth/joint_states', 'truth/tip/deflection'}
    sim, sink = make(marker_rate=10.0)
    sim.start()
    # every output of the scene that reads the schedule went out at the start
    assert {t for t, _, _ in sink.rows} == {
        o.name for o in outputs.OUTPUTS
        if o.rate != outputs.DIAGNOSTICS and o.scenes == outputs.EVERY_SCENE}


def test_lockstep_after_a_reset_the_late_answer_releases_nothing():
    sim, sink = make(lockstep=True, real_time_factor=0.0, publish_rate=100.0)
    sim.connect()
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.01) and sim.awaiting
    states = len(sink.topic('joint_states'))
    sim.reset()          # the answer to the state at 0.01 is on its way: no state offered yet
    assert len(sink.topic('joint_states')) == states and not sim.awaiting
    assert sim.holding == 'lockstep: waiting for the answer to the state before the reset'
    with pytest.raises(LateCommand, match='late'):
        sim.command(VELOCITY, 0.1)
    # refused as late, it moved nothing; the reset state is offered now
    assert sim.time == pytest.approx(0.01) and sim.engine.drive.rate == 0.0
    (ns, (angle, rate, _, _)), = sink.topic('joint_states')[states:]
    assert (ns, angle, rate) == (10_000_000, 0.0, 0.0) and sim.awaiting
    sim.command(VELOCITY, 0.2)       # the answer to the reset state releases a period
    assert sim.time == pytest.approx(0.02) and sim.engine.drive.rate == 0.2
    for _ in range(20):              # resets in a row: still one answer due, one state offered
        sim.reset()
    with pytest.raises(LateCommand):
        sim.command(VELOCITY, 0.1)
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.03) and sim.unpaired == 2


def test_lockstep_a_command_with_no_state_offered_releases_nothing():
    sim, _ = make(lockstep=True, real_time_factor=0.0, publish_rate=100.0, stop_time=0.01)
    sim.connect()
    sim.command(VELOCITY, 0.1)
    sim.command(VELOCITY, 0.1)      # the answer at stop_time: no period to release
    sim.command(VELOCITY, 0.1)      # a duplicate
    assert sim.time == pytest.approx(0.01) and not sim.awaiting and sim.unpaired == 1


def test_lockstep_a_controller_that_takes_over_is_offered_the_awaited_state():
    sim, sink = make(lockstep=True, real_time_factor=0.0, publish_rate=100.0)
    sim.connect()
    sim.command(VELOCITY, 0.1)
    offered = sink.topic('joint_states')[-1]
    sim.disconnect()                 # the controller died before it answered
    sim.tick()
    assert sim.holding == 'lockstep: waiting for a controller' and sim.time == pytest.approx(0.01)
    sim.connect()                    # a new one: the same state again, nothing else
    assert sink.topic('joint_states')[-1] == offered and sim.awaiting
    assert sink.rows[-1][0] in {o.name for o in outputs.STATE_OUTPUTS}
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.02)
    # a reset while no controller is there: the next controller gets the reset state
    sim.disconnect()
    sim.reset()
    sim.connect()
    assert sink.topic('joint_states')[-1][1][:2] == (0.0, 0.0)
    sim.command(VELOCITY, 0.1)
    assert sim.time == pytest.approx(0.03)


def test_idle_says_when_only_an_outside_event_moves_the_simulation():
    wall = Wall()
    sim, _ = make(wall, lockstep=True, real_time_factor=0.0, publish_rate=100.0)
    assert sim.idle                         # waiting for a controller
    sim.connect()
    assert sim.idle                         # waiting for the answer
    sim.command(VELOCITY, 0.1)
    assert sim.idle and sim.time == pytest.approx(0.01)
    sim.change({'lockstep': False, 'stop_time': 0.05})
    assert not sim.idle                     # free-running to stop_time
    wall.now += 1.0
    sim.tick()
    assert sim.time == pytest.approx(0.05) and sim.idle     # at stop_time
    sim.change({'stop_time': 0.0})
    assert not sim.idle
    sim.pause(True)
    assert sim.idle
    sim.grant(3)
    assert not sim.idle


def test_diagnostics_warn_once_the_tip_passes_where_the_linear_model_misses_the_target():
    from flexbeam_sim.planning import model_form
    target = 0.001
    limit = model_form.deflection_for(target)
    for settings, warns in (({'accuracy_target': target}, True), ({}, False)):
        sim, _ = make(**settings)
        sim.reset()
        length = sim.engine.plant.beam.length
        seen = []
        for _ in range(150):
            obs = sim.step(velocity=0.3)
            model = sim.statuses()[2]
            assert model.part == 'model'
            seen.append((abs(sim.engine.plant.tip_deflection) / length, model))
        passed = [status for deflection, status in seen if deflection > limit]
        below = [status for deflection, status in seen if deflection < 0.99 * limit]
        assert passed and below and obs.time > 1.0
        assert all(status.level == 0 for status in below)
        if warns:
            assert all(status.level == 1 for status in passed)
            assert 'large_deflection' in passed[0].message
            assert f'accuracy target {target:g}' in passed[0].message
        else:
            assert all(status.level == 0 for status in passed)


def test_a_geometrically_exact_beam_gets_no_linear_model_warning():
    # the large-deflection effect is the remedy the warning names: with it on, nothing to warn of
    from flexbeam_sim.planning import model_form
    target = 0.001
    limit = model_form.deflection_for(target)
    sim = Simulator(scene='scenes/large_deflection.yaml', clock=Wall(),
                    accuracy_target=target, grid_points=8)
    sim.reset()
    length = sim.engine.plant.beam.length
    deepest = 0.0
    for _ in range(150):
        sim.step(velocity=0.3)
        deepest = max(deepest, abs(sim.engine.plant.tip_deflection) / length)
        assert sim.statuses()[2].level == 0, sim.statuses()[2].message
    assert deepest > limit
