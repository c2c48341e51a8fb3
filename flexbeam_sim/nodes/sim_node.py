"""The `sim` node: the flexible beam on its hub, stepped in (scaled) real time.

Topics (relative names, SPEC §7; SI units):

- subscribes ``hub/cmd_velocity`` (std_msgs/Float64, rad/s), ``hub/cmd_torque``
  (std_msgs/Float64, N m), ``hub/trajectory`` (trajectory_msgs/JointTrajectory,
  joint ``hub``);
- publishes at ``publish_rate`` (simulation time) ``joint_states`` (position θ,
  velocity θ̇, effort = hub torque), ``tip/deflection`` and ``hub/torque``
  (std_msgs/Float64), ``beam/marker`` (visualization_msgs/Marker LINE_STRIP of
  the deformed beam in ``frame_id``), ``/clock`` whenever ``real_time_factor``
  is not 1; ``diagnostics`` every ``diagnostics_period`` wall seconds.
- service ``~/reset`` (std_srvs/Trigger): hub back to angle 0 at rest, beam
  undeformed, velocity drive at 0; clears a validity fault.

Drive arbitration: the most recent *accepted* command selects the mode.

- ``hub/cmd_velocity``: velocity mode, the rate is held until the next
  command; a jump in rate acts as a one-step impulse (the hub torque shows it).
- ``hub/cmd_torque``: torque mode, the hub turns freely under the torque
  (hub and beam solved together each step).
- ``hub/trajectory``: the hub follows the profile on the simulation clock,
  from ``header.stamp`` (zero or past: from the next step; the hub holds its
  angle until a future stamp).  Velocities are held from point to point,
  positions are joined linearly.  After the last point the drive is velocity
  mode holding the last point's velocity (0 if it gives only a position).
- ``command_timeout`` > 0: a velocity or torque command older than that
  (simulation seconds) falls back to rate 0 / torque 0 in its mode.
- The active drive is the ``mode`` and ``setpoint`` of the ``drive`` status in
  ``diagnostics``.

Refused commands (NaN, inf, beyond ``max_velocity``/``max_torque``, malformed
trajectories, or any command while the model is stopped) never reach the
plant: they change neither the state nor the mode; each is counted in
``diagnostics`` and logged with a throttled warning.

Clock: with ``real_time_factor`` k > 0 a timer advances the model to k times
the elapsed wall time, in batches of at most BATCH_BUDGET wall seconds; time
stamps then start at the wall-clock time of start-up, so with k = 1 they
follow the wall clock.  With k = 0 it steps as fast as it can from t = 0 and
publishes ``/clock`` (other nodes use ``use_sim_time``).  A model that cannot
keep up is reported (WARN, achieved factor, steps behind, overruns); after
falling more than MAX_LAG wall seconds behind it drops the backlog instead
of bursting to catch up, and counts the dropped simulation time.

Validity: when the deflection passes 10 % of L or the state stops being
finite, the node stops advancing, stops publishing the state, reports ERROR
in ``diagnostics`` and waits for ``~/reset``.

Recording: every publication goes through ``_emit`` and every accepted or
refused command through ``_note_command``; a recorder plugs in by appending
to ``output_taps`` / ``command_taps``.  The ``record`` parameter (or
``sim --record FILE``) attaches ``recording.NodeRecording``; the file is
closed (summary written) by ``destroy_node``, also after Ctrl-C / SIGTERM.
"""
from __future__ import annotations

import math
from pathlib import Path
import signal
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.model.methods import FD_METHODS
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.planning import accuracy
from flexbeam_sim.sim.engine import check_torque
from flexbeam_sim.sim.engine import check_velocity
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import trajectory_profile
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

BATCH_BUDGET = 0.02     # s of wall time per stepping batch: bounds command and service latency
MAX_LAG = 0.5           # s of wall time behind the requested pace before the backlog is dropped
FAST_PERIOD = 1e-3      # s, stepping timer when running as fast as possible
MODEL_PARAMETERS = ('accuracy_target', 'scene', 'grid_points', 'time_step', 'method')
STARTUP_ONLY = ('record',)


class StartupError(RuntimeError):
    """The node cannot start with the given parameters; the message says why."""


PARAMETERS = {
    'scene': (DEFAULT_SCENE, _describe(
        'Scene YAML (beam and hub, SI units): a path, or a file name in the package config/.')),
    'grid_points': (20, _describe('Grid cells N along the beam.', integer=(5, 2000))),
    'accuracy_target': (0.0, _describe(
        'RMS tip-deflection error / peak to meet (e.g. 0.01); picks the cheapest grid_points and '
        'time_step the measured cost model (config/accuracy_cost.csv) expects to meet it, '
        'overriding both. 0 = off.', floating=(0.0, 0.5))),
    'time_step': (1e-3, _describe('Model time step, s.', floating=(1e-6, 0.1))),
    'method': ('fd', _describe('Finite-difference scheme.',
                               constraints='one of: ' + ', '.join(FD_METHODS))),
    'real_time_factor': (1.0, _describe(
        'Simulated seconds per wall second; 0 = as fast as possible, publishing /clock.',
        floating=(0.0, 1000.0))),
    'publish_rate': (100.0, _describe(
        'Output rate in simulation time, Hz (at most one output per model step).',
        floating=(0.01, 1e5))),
    'record': ('', _describe('MCAP file to record to; empty = off. Read at start-up.')),
    'max_velocity': (10.0, _describe('Largest accepted hub rate command, rad/s.',
                                     floating=(0.0, 1000.0))),
    'max_torque': (10.0, _describe('Largest accepted hub torque command, N m.',
                                   floating=(0.0, 1e4))),
    'command_timeout': (0.0, _describe(
        'Simulation seconds a velocity/torque command is held; then rate 0 / torque 0. 0 = forever.',
        floating=(0.0, 1e6))),
    'frame_id': ('world', _describe('Frame of beam/marker (the hub axis at the origin).')),
    'stop_time': (0.0, _describe(
        'Pause when simulation time reaches this, s; 0 = never. Raise it to resume.',
        floating=(0.0, 1e9))),
    'diagnostics_period': (1.0, _describe('Wall seconds between diagnostics.',
                                          floating=(0.01, 60.0))),
}


class SimNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('sim', **kwargs)
        try:
            for name, (default, descriptor) in PARAMETERS.items():
                self.declare_parameter(name, default, descriptor)
        except ParameterException as err:
            self.destroy_node()
            raise StartupError(str(err)) from None
        self._settings = {name: self.get_parameter(name).value for name in PARAMETERS}
        problem = self._check_settings(self._settings)
        plant = None
        if problem is None:
            try:
                plant = self._build_plant(self._settings)
            except ValueError as err:     # ParameterError included
                problem = str(err)
        if problem is not None:
            self.destroy_node()
            raise StartupError(problem)
        self._warn_unknown_overrides()

        self.output_taps = []    # f(topic, msg, stamp_ns) for every publication
        self.command_taps = []   # f(topic, msg, accepted, reason) for every command
        self._lock = threading.Lock()
        self._engine = Engine(plant)
        self._accepted = self._refused = 0
        self._refused_reported = 0
        self._last_refusal = ''
        self._overruns = self._slips = 0
        self._slips_reported = 0
        self._dropped = 0.0
        self._lag = 0.0
        self._pending_plant = None
        self._fault_logged = False
        self._origin_ns = time.time_ns() if self._settings['real_time_factor'] > 0 else 0
        self._apply_limits()

        self._outputs = {
            'joint_states': self.create_publisher(JointState, 'joint_states', 10),
            'tip/deflection': self.create_publisher(Float64, 'tip/deflection', 10),
            'hub/torque': self.create_publisher(Float64, 'hub/torque', 10),
            'beam/marker': self.create_publisher(Marker, 'beam/marker', 10),
            '/clock': self.create_publisher(ClockMsg, '/clock', 10),
            'diagnostics': self.create_publisher(DiagnosticArray, 'diagnostics', 10),
        }
        self.create_subscription(Float64, 'hub/cmd_velocity', self._on_cmd_velocity, 10)
        self.create_subscription(Float64, 'hub/cmd_torque', self._on_cmd_torque, 10)
        self.create_subscription(JointTrajectory, 'hub/trajectory', self._on_trajectory, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # Timers run on the steady clock: the node's own clock may follow the
        # /clock it publishes (use_sim_time), which would pace it by itself.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._step_timer = None
        self._diag_timer = None
        self._restart_timers()
        self._reanchor()
        self._window = (time.perf_counter(), self._engine.time)
        self._achieved = 0.0
        self.recording = None
        if self._settings['record']:
            from flexbeam_sim.nodes.recording import NodeRecording
            from flexbeam_sim.nodes.recording import RecordingError
            try:
                self.recording = NodeRecording(self, Path(self._settings['record']).expanduser())
            except RecordingError as err:
                self.destroy_node()
                raise StartupError(str(err)) from None
            self.get_logger().info(f'recording to {self.recording.path}')
        self._publish_outputs()
        if self._settings['accuracy_target'] > 0.0:
            self.get_logger().info(accuracy.choose(self._settings['accuracy_target'],
                                                   self._settings['method']).describe(
                                                       self._settings['accuracy_target']))
        self.get_logger().info(
            f"simulating {self._settings['scene']} with N = {plant.grid_points}, "
            f'dt = {plant.time_step:g} s, method {plant.method}, '
            f"real-time factor {self._settings['real_time_factor']:g}")

    # -- parameters ---------------------------------------------------------------
    @staticmethod
    def _check_settings(s) -> str | None:
        """Cross-field and string checks; numeric ranges are the descriptors' job."""
        if s['method'] not in FD_METHODS:
            return f"method '{s['method']}' unknown; choose one of {', '.join(FD_METHODS)}"
        if not s['frame_id']:
            return 'frame_id must not be empty'
        return None

    @staticmethod
    def _build_plant(s) -> Plant:
        grid_points, time_step = s['grid_points'], s['time_step']
        if s['accuracy_target'] > 0.0:
            choice = accuracy.choose(s['accuracy_target'], s['method'])
            grid_points, time_step = choice.grid_points, choice.time_step
        return Plant(load_scene(s['scene']), grid_points, time_step, s['method'])

    def _warn_unknown_overrides(self):
        # A misspelt name in a params file is otherwise ignored without a word.
        overrides = getattr(self, '_parameter_overrides', {}) or {}
        unknown = sorted(set(overrides) - set(PARAMETERS) - {'use_sim_time', 'start_type_description_service'})
        if unknown:
            self.get_logger().warning(f"ignoring unknown parameter(s): {', '.join(unknown)}")

    def _check_parameters(self, parameters) -> SetParametersResult:
        """Refuse a change with a reason; build a new plant here, so applying cannot fail."""
        changed = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        for name in STARTUP_ONLY:
            if name in changed and changed[name] != self._settings[name]:
                return SetParametersResult(successful=False,
                                           reason=f'{name} is read at start-up; restart the node to change it')
        candidate = {**self._settings, **changed}
        problem = self._check_settings(candidate)
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        self._pending_plant = None
        if any(candidate[k] != self._settings[k] for k in MODEL_PARAMETERS):
            try:
                self._pending_plant = self._build_plant(candidate)
            except ValueError as err:
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        changed = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        with self._lock:
            # Runs between timer callbacks, hence between model steps.
            self._settings.update(changed)
            if self._pending_plant is not None:
                self._engine.replace_plant(self._pending_plant)
                self._pending_plant = None
                p = self._engine.plant
                self.get_logger().info(f'rebuilt the model: N = {p.grid_points}, dt = {p.time_step:g} s, '
                                       f'method {p.method}, scene {self._settings["scene"]}')
            self._apply_limits()
            self._reanchor()
        if {'real_time_factor', 'publish_rate', 'diagnostics_period'} & set(changed):
            self._restart_timers()

    def _apply_limits(self):
        s = self._settings
        self._limits = Limits(s['max_velocity'], s['max_torque'])
        self._timeout = s['command_timeout']
        self._publish_period = 1.0 / s['publish_rate']
        self._next_publish = self._publish_after(self._engine.time)

    def _publish_after(self, t: float) -> float:
        period = self._publish_period
        return (math.floor(t / period + 1e-6) + 1) * period

    # -- clock ----------------------------------------------------------------------
    def _restart_timers(self):
        for timer in (self._step_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        rtf = self._settings['real_time_factor']
        period = FAST_PERIOD if rtf == 0 else min(max(self._publish_period / rtf, 1e-3), 0.02)
        self._step_timer = self.create_timer(period, self._tick, clock=self._steady)
        self._diag_timer = self.create_timer(self._settings['diagnostics_period'],
                                             self._publish_diagnostics, clock=self._steady)

    def _reanchor(self):
        """Pace from here: the requested factor applies to wall time from now on."""
        self._anchor = (time.perf_counter(), self._engine.time)
        self._lag = 0.0

    def _tick(self):
        with self._lock:
            engine = self._engine
            dt = engine.plant.time_step
            rtf = self._settings['real_time_factor']
            stop = self._settings['stop_time']
            now = time.perf_counter()
            if engine.fault is not None:
                return
            due = sys.maxsize
            if rtf > 0:
                target = self._anchor[1] + rtf * (now - self._anchor[0])
                due = int((target - engine.time) / dt + 1e-6)
            if stop > 0:
                until_stop = int((stop - engine.time) / dt + 1e-6)
                if until_stop <= 0:
                    self._reanchor()    # paused: no backlog accrues
                    return
                due = min(due, until_stop)
            if due <= 0:
                return
            self._advance(due, now + BATCH_BUDGET)
            if rtf > 0 and engine.fault is None:
                self._lag = max(0.0, target - engine.time)
                if self._lag >= dt:
                    self._overruns += 1
                if self._lag > MAX_LAG * rtf:
                    self._dropped += self._lag
                    self._slips += 1
                    self.get_logger().warning(
                        f'cannot keep up with real-time factor {rtf:g}: dropped {self._lag:.3f} s '
                        f'of simulation time (see diagnostics)', throttle_duration_sec=5.0)
                    self._reanchor()

    def _advance(self, count: int, deadline: float) -> None:
        engine, timeout = self._engine, self._timeout
        tolerance = 1e-6 * engine.plant.time_step
        clock = time.perf_counter
        for _ in range(count):
            if not engine.step(timeout):
                self._on_fault()
                return
            if engine.time >= self._next_publish - tolerance:
                self._publish_outputs()
            if clock() > deadline:
                return

    # -- outputs --------------------------------------------------------------------
    def _emit(self, topic: str, msg, stamp_ns: int) -> None:
        """Every publication goes through here (a recorder taps it)."""
        self._outputs[topic].publish(msg)
        for tap in self.output_taps:
            tap(topic, msg, stamp_ns)

    def _stamp_ns(self) -> int:
        return self._origin_ns + int(round(self._engine.time * 1e9))

    def _publish_outputs(self) -> None:
        engine = self._engine
        plant = engine.plant
        ns = self._stamp_ns()
        t = messages.stamp(ns)
        if self._settings['real_time_factor'] != 1.0:
            self._emit('/clock', messages.clock(t), ns)
        angle, torque = plant.hub_angle, plant.hub_torque
        self._emit('joint_states', messages.joint_state(t, angle, plant.hub_rate, torque), ns)
        self._emit('tip/deflection', messages.float64(plant.tip_deflection), ns)
        self._emit('hub/torque', messages.float64(torque), ns)
        x, v = plant.beam_shape()
        self._emit('beam/marker', messages.beam_marker(
            t, self._settings['frame_id'], angle, plant.beam.hub_radius, x, v), ns)
        self._next_publish = self._publish_after(engine.time)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            self._emit('diagnostics', messages.diagnostics(
                messages.stamp(self._stamp_ns()), self._statuses()), self._stamp_ns())

    def _statuses(self):
        engine, plant, s = self._engine, self._engine.plant, self._settings
        name = self.get_name()
        wall, sim = time.perf_counter(), engine.time
        span = wall - self._window[0]
        if span > 0:
            self._achieved = (sim - self._window[1]) / span
        self._window = (wall, sim)
        rtf, stop = s['real_time_factor'], s['stop_time']
        paused = stop > 0 and sim >= stop - 1e-6 * plant.time_step
        steps_behind = int(self._lag / plant.time_step)
        slipped = self._slips > self._slips_reported
        self._slips_reported = self._slips
        if engine.fault is not None:
            clock_level, clock_text = messages.OK, 'stopped (model fault)'
        elif paused:
            clock_level, clock_text = messages.OK, f'paused at stop_time {stop:g} s'
        elif rtf > 0 and (slipped or self._lag > 2 * max(self._publish_period, 0.02) * rtf):
            clock_level = messages.WARN
            clock_text = (f'behind real time: achieved {self._achieved:.3g}x of {rtf:g}x, '
                          f'{steps_behind} steps behind, {self._dropped:.3f} s dropped')
        else:
            clock_level = messages.OK
            clock_text = (f'running at {self._achieved:.3g}x' if rtf > 0
                          else f'free-running at {self._achieved:.3g}x, publishing /clock')
        clock = messages.diagnostic_status(f'{name}: clock', clock_level, clock_text, {
            'simulation time (s)': f'{sim:.6f}',
            'requested real-time factor': rtf,
            'achieved real-time factor': f'{self._achieved:.4g}',
            'model steps': engine.steps,
            'steps behind': steps_behind,
            'overruns': self._overruns,
            'backlog drops': self._slips,
            'dropped simulation time (s)': f'{self._dropped:.6f}',
            'time step (s)': plant.time_step,
            'grid points': plant.grid_points,
            'method': plant.method,
            'publish rate (Hz)': s['publish_rate'],
            'scene': s['scene'],
        })
        drive = engine.drive
        fresh_refusals = self._refused - self._refused_reported
        self._refused_reported = self._refused
        drive_level = messages.WARN if (fresh_refusals or drive.timed_out) else messages.OK
        drive_text = drive.describe()
        if fresh_refusals:
            drive_text += f'; refused {fresh_refusals} command(s): {self._last_refusal}'
        drive_status = messages.diagnostic_status(f'{name}: drive', drive_level, drive_text, {
            'mode': drive.mode,
            'setpoint': drive.describe(),
            'accepted commands': self._accepted,
            'refused commands': self._refused,
            'last refusal': self._last_refusal,
            'command timeouts': drive.timeouts,
            'command timeout (s)': self._timeout,
            'max velocity (rad/s)': self._limits.max_velocity,
            'max torque (N m)': self._limits.max_torque,
        })
        if engine.fault is not None:
            model_level = messages.ERROR
            model_text = f'stopped: {engine.fault}; call {self._reset_name()} to restart'
        else:
            model_level, model_text = messages.OK, 'valid'
        model = messages.diagnostic_status(f'{name}: model', model_level, model_text, {
            'validity': engine.fault or 'valid',
            'hub angle (rad)': f'{plant.hub_angle:.9g}',
            'hub rate (rad/s)': f'{plant.hub_rate:.9g}',
            'hub torque (N m)': f'{plant.hub_torque:.9g}',
            'tip deflection (m)': f'{plant.tip_deflection:.9g}',
            'energy (J)': f'{plant.energy:.9g}',
        })
        return [clock, drive_status, model]

    # -- faults and reset -------------------------------------------------------------
    def _reset_name(self) -> str:
        return f'{self.get_fully_qualified_name()}/reset'

    def _on_fault(self) -> None:
        engine = self._engine
        self.get_logger().error(
            f'stopped at t = {engine.time:.4f} s: {engine.fault}. The state is no longer '
            f'published. To restart: ros2 service call {self._reset_name()} std_srvs/srv/Trigger')
        # publish at once: waiting for the diagnostics timer would hide the stop
        self._emit('diagnostics', messages.diagnostics(
            messages.stamp(self._stamp_ns()), self._statuses()), self._stamp_ns())

    def _on_reset(self, request, response):
        with self._lock:
            fault = self._engine.fault
            self._engine.reset()
            self._reanchor()
            self._next_publish = self._publish_after(self._engine.time)
            self._note_command('reset', Empty(), True, '')   # so a recording can replay it
            self._publish_outputs()
        response.success = True
        response.message = ('reset: hub at 0 rad and at rest, beam undeformed, velocity 0'
                            + (f' (cleared: {fault})' if fault else ''))
        self.get_logger().info(response.message)
        return response

    # -- commands -----------------------------------------------------------------
    def _on_cmd_velocity(self, msg: Float64) -> None:
        def accept(engine):
            engine.drive.command_velocity(check_velocity(msg.data, self._limits), engine.time)
        self._command('hub/cmd_velocity', msg, accept)

    def _on_cmd_torque(self, msg: Float64) -> None:
        def accept(engine):
            engine.drive.command_torque(check_torque(msg.data, self._limits), engine.time)
        self._command('hub/cmd_torque', msg, accept)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        def accept(engine):
            now = engine.time
            requested = messages.nanoseconds(msg.header.stamp)
            start = max(now, (requested - self._origin_ns) * 1e-9) if requested else now
            engine.drive.command_trajectory(
                trajectory_profile(msg, start, engine.plant.hub_angle, self._limits))
        self._command('hub/trajectory', msg, accept)

    def _command(self, topic, msg, accept) -> None:
        with self._lock:
            try:
                if self._engine.fault is not None:
                    raise CommandRefused(f'the model is stopped ({self._engine.fault}); '
                                         f'call {self._reset_name()} first')
                accept(self._engine)
            except CommandRefused as err:
                self._note_command(topic, msg, False, str(err))
                return
            self._note_command(topic, msg, True, '')

    def _note_command(self, topic, msg, accepted: bool, reason: str) -> None:
        """Every command's outcome goes through here (a recorder taps it)."""
        if accepted:
            self._accepted += 1
        else:
            self._refused += 1
            self._last_refusal = f'{topic}: {reason}'
            self.get_logger().warning(f'refused {self._last_refusal}', throttle_duration_sec=1.0)
        for tap in self.command_taps:
            tap(topic, msg, accepted, reason)

    def destroy_node(self):
        recording = getattr(self, 'recording', None)
        if recording is not None and not recording.closed:
            with self._lock:
                recording.close()
            if self.context.ok():   # after Ctrl-C / SIGTERM rosout is gone
                self.get_logger().info(f'recording closed: {recording.path}')
        return super().destroy_node()

    # -- for tests and tools ------------------------------------------------------------
    @property
    def simulation_time(self) -> float:
        return self._engine.time

    @property
    def engine(self) -> Engine:
        return self._engine


def split_record_flag(args):
    """(args without `--record FILE` / `--record=FILE`, FILE or None); only before --ros-args."""
    args = list(sys.argv if args is None else args)
    end = args.index('--ros-args') if '--ros-args' in args else len(args)
    path = None
    for i, arg in enumerate(args[:end]):
        if arg == '--record' and i + 1 < end:
            path = args[i + 1]
            return args[:i] + args[i + 2:], path
        if arg.startswith('--record='):
            return args[:i] + args[i + 1:], arg.split('=', 1)[1]
    return args, path


def main(args=None) -> int:
    """`sim [--record FILE] [--ros-args ...]`; --record is the `record` parameter."""
    args, record = split_record_flag(args)
    # rclpy's own SIGINT/SIGTERM handlers shut the context down under a running
    # callback (RCLError 'context is invalid' mid-publish); ours only ask the
    # loop below to stop between callbacks, so the recording closes cleanly.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    overrides = [Parameter('record', value=record)] if record else []
    try:
        node = SimNode(parameter_overrides=overrides)
    except StartupError as err:
        rclpy.logging.get_logger('sim').fatal(f'cannot start: {err}')
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()     # closes the recording: summary written
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
