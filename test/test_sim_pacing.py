"""The pacer and the status report alone, on a wall clock the test moves by hand."""
from pathlib import Path

from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.pacing import FAST_PERIOD
from flexbeam_sim.sim.pacing import MAX_LAG
from flexbeam_sim.sim.pacing import next_publication
from flexbeam_sim.sim.pacing import Pacer
from flexbeam_sim.sim.pacing import SLOWEST_PERIOD
from flexbeam_sim.sim.pacing import timer_period
from flexbeam_sim.sim.status import ERROR
from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Settings
from flexbeam_sim.sim.status import StatusReport
from flexbeam_sim.sim.status import WARN
import pytest
from wall_clock import Wall

DT = 1e-3


def test_steps_due_follow_the_factor_and_stop_at_stop_time():
    wall = Wall()
    pacer = Pacer(wall)
    assert pacer.due(0.0, DT, 2.0, 0.0) == 0
    wall.now += 0.1
    assert pacer.due(0.0, DT, 2.0, 0.0) == 200              # twice the wall time
    assert pacer.due(0.0, DT, 2.0, 0.05) == 50               # not past stop_time
    assert pacer.due(0.05, DT, 2.0, 0.05) == 0               # paused there ...
    wall.now += 1.0
    assert pacer.due(0.05, DT, 2.0, 0.0) == 2000             # ... and no backlog accrued
    assert pacer.due(0.0, DT, 0.0, 0.0) > 10 ** 9            # free-running: as many as fit


def test_keeping_up_falling_behind_and_dropping_the_backlog():
    wall = Wall()
    pacer = Pacer(wall)
    wall.now += 0.1
    pacer.due(0.0, DT, 1.0, 0.0)
    assert pacer.settle(0.1, DT, 1.0) == 0.0                  # kept up
    assert (pacer.lag, pacer.overruns, pacer.slips) == (0.0, 0, 0)
    wall.now += 0.1
    pacer.due(0.1, DT, 1.0, 0.0)
    assert pacer.settle(0.15, DT, 1.0) == 0.0                 # behind, within MAX_LAG
    assert pacer.lag == pytest.approx(0.05) and pacer.overruns == 1
    wall.now += 2 * MAX_LAG
    pacer.due(0.15, DT, 1.0, 0.0)
    dropped = pacer.settle(0.16, DT, 1.0)
    assert dropped == pytest.approx(2 * MAX_LAG + 0.05 - 0.01)
    assert (pacer.slips, pacer.dropped, pacer.lag) == (1, dropped, 0.0)
    wall.now += 0.01                                           # paced from the drop on
    assert pacer.due(0.16, DT, 1.0, 0.0) == 10


def test_achieved_factor_is_measured_per_window():
    wall = Wall()
    pacer = Pacer(wall)
    wall.now += 2.0
    assert pacer.window(1.0) == pytest.approx(0.5)
    wall.now += 1.0
    assert pacer.window(4.0) == pytest.approx(3.0)


def test_timer_period_and_publication_times():
    assert timer_period(0.0, 0.01) == FAST_PERIOD
    assert timer_period(1.0, 0.01) == 0.01
    assert timer_period(1.0, 10.0) == SLOWEST_PERIOD
    assert timer_period(1000.0, 0.01) == FAST_PERIOD
    assert next_publication(0.0, 0.01) == pytest.approx(0.01)
    assert next_publication(0.03, 0.01) == pytest.approx(0.04)     # t itself is past
    assert next_publication(0.0349, 0.01) == pytest.approx(0.04)


def _report_of(report, engine, pacer, rtf=1.0, stop=0.0):
    settings = Settings(rtf, stop, 100.0, 'thesis.yaml', '/sim/reset')
    statuses = report.statuses(engine, pacer, settings)
    assert [s.part for s in statuses] == ['clock', 'drive', 'model']
    return {s.part: s for s in statuses}


def test_status_report_warns_once_per_refusal_and_slip_and_reports_faults():
    beam = load_beam(Path(__file__).resolve().parents[1] / 'config' / 'beam_thesis.yaml')
    engine = Engine(Plant(beam), Limits(1.0, 1.0))
    wall = Wall()
    pacer = Pacer(wall)
    report = StatusReport()
    first = _report_of(report, engine, pacer)
    assert [s.level for s in first.values()] == [OK, OK, OK]
    assert first['model'].values['validity'] == 'valid'

    try:
        engine.command(VELOCITY, 5.0)
    except ValueError:
        pass
    refused = _report_of(report, engine, pacer)['drive']
    assert refused.level == WARN and 'refused 1 command(s): velocity: ' in refused.message
    assert refused.values['refused commands'] == 1
    assert _report_of(report, engine, pacer)['drive'].level == OK      # said once

    wall.now += 3 * MAX_LAG
    pacer.due(0.0, DT, 1.0, 0.0)
    pacer.settle(0.0, DT, 1.0)
    clock = _report_of(report, engine, pacer)['clock']
    assert clock.level == WARN and 'behind real time' in clock.message
    assert clock.values['backlog drops'] == 1
    assert _report_of(report, engine, pacer)['clock'].level == OK

    assert 'paused at stop_time' in _report_of(report, engine, pacer, stop=1e-9)['clock'].message
    assert 'free-running' in _report_of(report, engine, pacer, rtf=0.0)['clock'].message
    engine.fault = 'state is not finite'
    model = _report_of(report, engine, pacer)['model']
    assert model.level == ERROR and 'call /sim/reset to restart' in model.message
    assert model.values['validity'] == 'state is not finite'
