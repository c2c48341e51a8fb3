"""
What the `sim` node reports in its diagnostics, as plain data.

No ROS here: `StatusReport.statuses` reads the engine and the pacer and
returns one `Status` for each of the clock, the drive and the model; the node
turns them into diagnostic_msgs.  The report remembers what it said last, so
that refusals and dropped backlogs since the previous report raise a WARN
once and then clear.
"""
from __future__ import annotations

from dataclasses import dataclass

from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.pacing import Pacer
from flexbeam_sim.sim.pacing import SLOWEST_PERIOD
from flexbeam_sim.sim.rebuild import SLOW_BUILD

OK, WARN, ERROR = 0, 1, 2     # the levels of diagnostic_msgs/DiagnosticStatus


@dataclass(frozen=True)
class Status:
    part: str          # 'clock', 'drive' or 'model'
    level: int         # OK, WARN or ERROR
    message: str
    values: dict       # key -> value shown beside the message


@dataclass(frozen=True)
class Settings:
    """The node settings the report shows."""

    real_time_factor: float
    stop_time: float
    publish_rate: float
    scene: str
    reset_name: str    # how a user clears a fault
    holding: str = ''  # why the node is not advancing (paused, lockstep), if it is not
    rebuilding: str = ''        # the model being built beside the running one (sim/rebuild.py)
    rebuilding_for: float = 0.0     # wall s since it was asked for
    rebuild_failed: str = ''    # why the last model change failed, until the next one
    accuracy_target: float = 0.0
    # tip / L past which the linear beam's own error exceeds the target (0: no target)
    linear_limit: float = 0.0


class StatusReport:
    """The statuses of one node, with counts since the previous report."""

    def __init__(self):
        self._refused_reported = 0
        self._slips_reported = 0

    def statuses(self, engine: Engine, pacer: Pacer, settings: Settings) -> list[Status]:
        return [self._clock(engine, pacer, settings), self._drive(engine),
                self._model(engine, settings)]

    def _clock(self, engine, pacer, s) -> Status:
        plant, sim = engine.plant, engine.time
        achieved = pacer.window(sim)
        rtf, stop = s.real_time_factor, s.stop_time
        paused = stop > 0 and sim >= stop - 1e-6 * plant.time_step
        steps_behind = int(pacer.lag / plant.time_step)
        slipped = pacer.slips > self._slips_reported
        self._slips_reported = pacer.slips
        publish_period = 1.0 / s.publish_rate
        if engine.fault is not None:
            level, text = OK, 'stopped (model fault)'
        elif paused:
            level, text = OK, f'paused at stop_time {stop:g} s'
        elif s.holding:
            level, text = OK, s.holding
        elif rtf > 0 and (slipped or pacer.lag > 2 * max(publish_period, SLOWEST_PERIOD) * rtf):
            level = WARN
            text = (f'behind real time: achieved {achieved:.3g}x of {rtf:g}x, '
                    f'{steps_behind} steps behind, {pacer.dropped:.3f} s dropped')
        else:
            level = OK
            text = (f'running at {achieved:.3g}x' if rtf > 0
                    else f'free-running at {achieved:.3g}x')
        return Status('clock', level, text, {
            'simulation time (s)': f'{sim:.6f}',
            'requested real-time factor': rtf,
            'achieved real-time factor': f'{achieved:.4g}',
            'model steps': engine.steps,
            'steps taken several at once': engine.linear_steps,
            'steps behind': steps_behind,
            'overruns': pacer.overruns,
            'longest stall over the window (s)': f'{pacer.stall:.3f}',
            'backlog drops': pacer.slips,
            'dropped simulation time (s)': f'{pacer.dropped:.6f}',
            'time step (s)': plant.time_step,
            'grid points': plant.grid_points,
            'method': plant.method,
            'publish rate (Hz)': s.publish_rate,
            'scene': s.scene,
        })

    def _drive(self, engine) -> Status:
        drive = engine.drive
        fresh = engine.refused - self._refused_reported
        self._refused_reported = engine.refused
        level = WARN if (fresh or drive.timed_out) else OK
        text = drive.describe()
        if fresh:
            text += f'; refused {fresh} command(s): {engine.last_refusal}'
        return Status('drive', level, text, {
            'mode': drive.mode,
            'setpoint': drive.describe(),
            'accepted commands': engine.accepted,
            'refused commands': engine.refused,
            'last refusal': engine.last_refusal,
            'command timeouts': drive.timeouts,
            'command timeout (s)': engine.timeout,
            'max velocity (rad/s)': engine.limits.max_velocity,
            'max torque (N m)': engine.limits.max_torque,
        })

    @staticmethod
    def _model(engine, s) -> Status:
        plant = engine.plant
        if engine.fault is not None:
            level, text = ERROR, f'stopped: {engine.fault}; call {s.reset_name} to restart'
        elif s.rebuild_failed:
            level = ERROR
            text = f'valid; the model change failed, the running model goes on: {s.rebuild_failed}'
        elif s.rebuilding:
            level = WARN if s.rebuilding_for > SLOW_BUILD else OK
            text = f'valid; rebuilding: {s.rebuilding}, since {s.rebuilding_for:.1f} s'
        else:
            level, text = OK, 'valid'
        deflection = abs(plant.tip_deflection) / plant.beam.length
        if level == OK and 0.0 < s.linear_limit < deflection:
            level = WARN
            text += (f'; the tip deflection {deflection:.2%} of L is past {s.linear_limit:.2%}, '
                     "where the linear model's own error exceeds the accuracy target "
                     f'{s.accuracy_target:g} (large deflections; the remedy is the scene switch '
                     'large_deflection)')
        return Status('model', level, text, {
            'validity': engine.fault or 'valid',
            'rebuilding': s.rebuilding or 'no',
            'last model change failure': s.rebuild_failed,
            'hub angle (rad)': f'{plant.hub_angle:.9g}',
            'hub rate (rad/s)': f'{plant.hub_rate:.9g}',
            'hub torque (N m)': f'{plant.hub_torque:.9g}',
            'tip deflection (m)': f'{plant.tip_deflection:.9g}',
            'energy (J)': f'{plant.energy:.9g}',
        })
