"""The output schedule alone: where a batch stops, and which steps carry /clock."""
import math
import random

from flexbeam_sim.sim.schedule import OutputSchedule
from flexbeam_sim.sim.schedule import UNWATCHED_STEPS
import pytest

DT = 1e-3


def time_at(step):
    return step * DT


def one_call_per_step(schedule, steps):
    """Give the /clock steps of a run cut after every step, as a batch landing everywhere."""
    return [s for start in range(steps) for s in schedule.clock_steps(start, start + 1, DT,
                                                                      time_at)]


@pytest.mark.parametrize('clock_rate', [100.0, 300.0, 7.0, 3000.0])
def test_where_the_calls_are_cut_does_not_move_a_clock_stamp(clock_rate):
    steps = 2000
    reference = one_call_per_step(OutputSchedule(0.01, math.inf, 1 / clock_rate), steps)
    assert reference and len(set(reference)) == len(reference)     # at most one per step
    rng = random.Random(1)
    for _ in range(5):
        cuts = sorted(rng.sample(range(1, steps), 40)) + [steps]
        schedule, got, start = OutputSchedule(0.01, math.inf, 1 / clock_rate), [], 0
        for end in cuts:
            got += schedule.clock_steps(start, end, DT, time_at)
            start = end
        assert got == reference


def test_each_clock_instant_falls_on_the_first_step_at_or_after_it():
    schedule = OutputSchedule(0.01, math.inf, 1 / 300)
    got = schedule.clock_steps(0, 1000, DT, time_at)
    # instant k / 300 s, steps of 1 ms: step ceil(10 k / 3)
    assert got == [math.ceil(10 * k / 3 - 1e-9) for k in range(1, 301)]
    # the next, 301 / 300 s, is not reached by step 1003; it is by step 1004
    assert schedule.clock_steps(1000, 1003, DT, time_at) == []
    assert schedule.clock_steps(1003, 1004, DT, time_at) == [1004]


def test_a_batch_stops_at_the_outputs_taken_else_on_a_fixed_grid():
    schedule = OutputSchedule(0.01, 1 / 30, 1 / 100)
    t = 0.012
    schedule.restart(t)
    assert schedule.steps_to_stop(t, DT, True, False) == 8            # state at 0.020
    assert schedule.steps_to_stop(t, DT, False, True) == 22           # marker at 0.0333...
    assert schedule.steps_to_stop(t, DT, True, True) == 8
    # nothing that reads the state: the next multiple of UNWATCHED_STEPS steps
    assert schedule.steps_to_stop(t, DT, False, False) == UNWATCHED_STEPS - 12
    assert schedule.steps_to_stop(UNWATCHED_STEPS * DT, DT, False, False) == UNWATCHED_STEPS
    assert schedule.steps_to_stop(0.0199999999, DT, True, False) >= 1


def test_what_is_due_where_a_batch_stopped():
    schedule = OutputSchedule(0.01, 1 / 30, 1 / 100)
    assert schedule.due(0.009, DT) == (False, False)
    assert schedule.due(0.010, DT) == (True, False)
    schedule.state_sent(0.010)
    assert schedule.due(0.010, DT) == (False, False)
    assert schedule.due(0.034, DT) == (True, True)
    schedule.marker_sent(0.034)
    assert schedule.next_marker == pytest.approx(2 / 30)
