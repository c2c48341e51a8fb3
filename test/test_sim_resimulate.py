"""
Resimulation alone, on recordings made here by an engine stepped like the node steps it.

The node-level test (test_nodes_replay.py) resimulates real MCAP files of the
real node; these cover the rules: following a fault through its reset,
parameter changes, and what counts as a difference or a problem.
"""
from types import SimpleNamespace as Msg

from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import RESET
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.resimulate import ParameterRecord
from flexbeam_sim.sim.resimulate import resimulate
import pytest

SETTINGS = {'scene': DEFAULT_SCENE, 'grid_points': 12, 'time_step': 1e-3, 'method': 'fd-staggered',
            'accuracy_target': 0.0, 'max_velocity': 50.0, 'max_torque': 10.0,
            'command_timeout': 0.0}
TOPIC = {VELOCITY: 'hub/cmd_velocity', TORQUE: 'hub/cmd_torque', RESET: 'reset'}


def diagnostics(engine):
    return Msg(status=[Msg(name='sim: clock', values=[]), Msg(name='sim: model', values=[
        Msg(key='validity', value=engine.fault or 'valid')])])


def record(script, ticks, changes=None, origin_ns=0):
    """
    Run an engine as the node runs it and record what the node records.

    `script` maps a tick to the commands given before that tick's step;
    `changes` maps a tick to settings changed before it.  A faulted engine
    does not step, so its clock stands still until a reset.
    """
    engine = Engine(sim_settings.build_plant(SETTINGS), sim_settings.limits(SETTINGS),
                    origin_ns=origin_ns)
    records = [ParameterRecord(origin_ns, 0, dict(SETTINGS), '', origin_ns)]
    settings = dict(SETTINGS)
    messages = []
    for tick in range(ticks):
        if tick in (changes or {}):
            settings = {**settings, **changes[tick]}
            if sim_settings.model_changed(records[-1].values, settings):
                engine.replace_plant(sim_settings.build_plant(settings))
            engine.limits = sim_settings.limits(settings)
            records.append(ParameterRecord(engine.stamp_ns(), engine.accepted, settings))
        for kind, value in script.get(tick, []):
            try:
                engine.command(kind, value)
            except CommandRefused:
                continue
            messages.append((TOPIC[kind], engine.stamp_ns(), Msg(data=value)))
        if engine.fault is not None:
            continue
        t = None
        if engine.step():
            t, plant = engine.stamp_ns(), engine.plant
            messages += [
                ('tip/deflection', t, Msg(data=plant.tip_deflection)),
                # the mean since the last publication, as the node reads it (sim/outputs.py)
                ('hub/torque', t, Msg(data=engine.mean_torque())),
                ('joint_states', t, Msg(position=[plant.hub_angle], velocity=[plant.hub_rate],
                                        effort=[plant.hub_torque]))]
            engine.mark_interval()
        if t is None or tick % 50 == 0:
            messages.append(('diagnostics', engine.stamp_ns(), diagnostics(engine)))
    return records, messages


# a jolt that faults, commands refused while stopped, a reset, and a run after it
FAULTING = {10: [(VELOCITY, 0.2)], 100: [(VELOCITY, 40.0)], 400: [(VELOCITY, 0.1)],
            420: [(RESET, None)], 430: [(TORQUE, 0.01)], 600: [(VELOCITY, -0.3)]}


def test_a_run_through_a_fault_and_its_reset_resimulates_exactly():
    records, messages = record(FAULTING, 800, origin_ns=1_000_000_000)
    assert any(t == 'diagnostics' and m.status[1].values[0].value != 'valid'
               for t, _, m in messages), 'the run did not fault'
    result = resimulate(records, messages)
    assert not result.problems, result.report()
    assert (result.faults, result.resets, result.commands) == (1, 1, 5)
    assert result.largest == 0.0
    outputs = [m for m in messages if m[0] in ('tip/deflection', 'hub/torque', 'joint_states')]
    assert result.outputs == len(outputs)
    last_reset = max(t for topic, t, _ in messages if topic == 'reset')
    assert sum(t > last_reset for _, t, _ in outputs) > 3 * 300    # compared after the reset


def test_parameter_changes_apply_where_they_were_made():
    changes = {200: {'grid_points': 16}, 300: {'max_velocity': 1.0}}
    script = {10: [(VELOCITY, 0.3)], 250: [(VELOCITY, 0.6)], 350: [(VELOCITY, 0.6)]}
    records, messages = record(script, 500, changes)
    result = resimulate(records, messages)
    assert not result.problems, result.report()
    assert result.parameter_changes == 2 and result.largest == 0.0


def test_a_changed_output_is_a_difference():
    records, messages = record({10: [(VELOCITY, 0.2)]}, 100)
    i = max(k for k, m in enumerate(messages) if m[0] == 'tip/deflection')
    topic, t, msg = messages[i]
    messages[i] = (topic, t, Msg(data=msg.data + 1e-6))
    result = resimulate(records, messages)
    assert result.max_diff['tip deflection (m)'] == pytest.approx(1e-6)
    assert not result.problems


def test_a_fault_the_recording_runs_through_is_a_problem():
    records, messages = record(FAULTING, 800)
    reset = next(k for k, m in enumerate(messages) if m[0] == 'reset')
    del messages[reset]
    result = resimulate(records, messages)
    assert any('without a reset' in p for p in result.problems), result.report()


def test_a_fault_at_another_step_is_a_problem():
    records, messages = record(FAULTING, 800)
    k, (topic, t, msg) = next(
        (k, m) for k, m in enumerate(messages)
        if m[0] == 'diagnostics' and m[2].status[1].values[0].value != 'valid')
    messages[k] = (topic, t, diagnostics(Msg(fault=None)))
    result = resimulate(records, messages)
    assert any(p.startswith('validity at') for p in result.problems), result.report()


def test_a_recorded_command_refused_now_is_a_problem():
    records, messages = record({10: [(VELOCITY, 0.2)]}, 50)
    records[0] = ParameterRecord(0, 0, {**SETTINGS, 'max_velocity': 0.1})
    result = resimulate(records, messages)
    assert any('refused now' in p for p in result.problems), result.report()
