"""
The `sim` node: the flexible beam on its hub, stepped in (scaled) real time.

A thin ROS adapter around the ROS-free core in flexbeam_sim/sim/: commands go
to `engine.Engine.command` (the drive rules and what is refused are written
once, in flexbeam_sim/sim/engine.py), `pacing.Pacer` says how many steps are
due, `status.StatusReport` says what the diagnostics show.  docs/architecture.md
describes the layers.

Topics (relative names; SI units):

- subscribes ``hub/cmd_velocity`` (std_msgs/Float64, rad/s), ``hub/cmd_torque``
  (std_msgs/Float64, N m), ``hub/trajectory`` (trajectory_msgs/JointTrajectory,
  joint ``hub``, started at ``header.stamp``);
- publishes at ``publish_rate`` (simulation time) ``joint_states`` (position,
  velocity, effort = hub torque), ``tip/deflection`` and ``hub/torque``
  (std_msgs/Float64); at ``marker_rate`` ``beam/marker``
  (visualization_msgs/Marker LINE_STRIP of the deformed beam in
  ``frame_id``); at ``clock_rate`` ``/clock`` (at every ``real_time_factor``);
  with a scene's ``sensors`` (flexbeam_sim/sim/sensors.py) the angle, rate
  and tip deflection on those topics are the measured ones, and the true
  state is published beside them on ``truth/joint_states`` and
  ``truth/tip/deflection``; ``diagnostics`` every ``diagnostics_period`` wall
  seconds (clock,
  drive and model status; a refused command raises a WARN there and a
  throttled warning in the log).  Each output is computed only at the
  instants it is published, and only while something subscribes to it
  or a recording taps it; it goes out as CDR bytes (nodes/messages.py).
- service ``~/reset`` (std_srvs/Trigger): hub back to angle 0 at rest, beam
  undeformed, velocity drive at 0; clears a validity fault.
- service ``~/pause`` (std_srvs/SetBool): true pauses, false resumes;
  topic ``~/step`` (std_msgs/UInt32): while paused, advance that many model
  steps (outputs at their usual instants), then pause again.

Lockstep (``lockstep`` true): the node advances one control period
(1 / ``publish_rate``), publishes, and waits for the next velocity or
torque command before it goes on, so a controller in the loop closes it
deterministically at any speed.  It starts once a controller is there (a
publisher on ``hub/cmd_velocity`` or ``hub/cmd_torque`` and a subscriber on
``joint_states`` and ``tip/deflection``): then it publishes the first state.

Several steps at once: between two stops of a batch the engine takes the
steps as one product where the model is linear (flexbeam_sim/sim/engine.py,
Engine.advance); the result is the same discrete solution up to round-off.
A batch stops at the instants of the outputs that read the state and are
taken; /clock instants never cut it, the node publishes those a call passed
after it, each stamped at its own step (flexbeam_sim/sim/schedule.py).

Clock: with ``real_time_factor`` k > 0 a timer advances the model to k times
the elapsed wall time (see flexbeam_sim/sim/pacing.py); stamps then start at
the wall-clock time of start-up, so with k = 1 they follow the wall clock.
With k = 0 it steps as fast as it can from t = 0.  In every mode ``/clock``
carries the simulation clock, the stamp of every output: a node with
``use_sim_time:=true`` follows the simulation whatever the factor, as with
Gazebo.  After a validity fault the node stops
advancing and publishing the state, reports ERROR and waits for ``~/reset``.

Model changes at run time (``scene``, ``grid_points``, ``time_step``,
``method``, ``accuracy_target``): the parameter callback only checks them,
cheaply (the scene, and a probe of the plant on a few cells), so that what is
wrong is refused with the reason; the new model is built in a worker thread
beside the running one, which goes on stepping, publishing and taking
commands, and is swapped in between steps (in lockstep between two control
periods, the node waiting for the build).  The rules (the newest change
wins; a failed build keeps the running model, reports ERROR and sets the
parameters back; what a recording holds) are written in
flexbeam_sim/sim/rebuild.py.

Recording: every publication goes through ``_emit`` and every accepted or
refused command (resets included) through ``_note_command``; a recorder plugs
in by appending to ``output_taps`` / ``command_taps``.  The ``record``
parameter (or ``sim --record FILE``) attaches ``recording.NodeRecording``;
the file is closed (summary written) by ``destroy_node``, also after Ctrl-C /
SIGTERM.
"""
from __future__ import annotations

import math
from pathlib import Path
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.model.methods import DEFAULT_METHOD
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.nodes import arguments
from flexbeam_sim.nodes import control_interfaces
from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.intake import COMMAND_DEPTH
from flexbeam_sim.nodes.intake import IntakeWatch
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.nodes.spinning import events_executor
from flexbeam_sim.nodes.spinning import init_stoppable
from flexbeam_sim.nodes.spinning import spin_until
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import RESET
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.pacing import BATCH_BUDGET
from flexbeam_sim.sim.pacing import Pacer
from flexbeam_sim.sim.pacing import timer_period
from flexbeam_sim.sim.schedule import OutputSchedule
from flexbeam_sim.sim.status import Settings as StatusSettings
from flexbeam_sim.sim.status import StatusReport
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty
from std_msgs.msg import Float64
from std_msgs.msg import UInt32
from std_srvs.srv import SetBool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

STARTUP_ONLY = ('record',)
# Settings whose change moves the pacer's anchor (the pace itself changes); other
# changes, and a rebuilt model, leave it, so a stall shows in the pacing figures.
PACE_SETTINGS = ('real_time_factor', 'stop_time', 'lockstep')
# Declared by rclpy itself; any other parameter not in PARAMETERS is a typo.
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
LEVELS = {0: messages.OK, 1: messages.WARN, 2: messages.ERROR}


class StartupError(RuntimeError):
    """The node cannot start with the given parameters; the message says why."""


PARAMETERS = {
    'scene': (DEFAULT_SCENE, _describe(
        'Scene YAML (beam and hub, SI units): a path, or a file name in the package config/.')),
    'grid_points': (20, _describe('Grid cells N along the beam.', integer=(5, 2000))),
    'accuracy_target': (0.0, _describe(
        'Largest error to meet in the scene at every hub rate up to max_velocity (e.g. 0.01): '
        'the RMS tip deflection error over accuracy_horizon relative to its peak, and the '
        'relative error of the first natural frequency. Picks the cheapest method, grid_points '
        'and time_step that meet both (by config/step_cost.csv), overriding all three. 0 = off.',
        floating=(0.0, 0.5))),
    'accuracy_horizon': (sim_settings.accuracy.DEFAULT_HORIZON, _describe(
        'Seconds of simulated motion the accuracy_target tip error is judged over (the error '
        'grows with time beyond it); used only with accuracy_target > 0.',
        floating=(0.01, 1e5))),
    'time_step': (1e-3, _describe('Model time step, s.', floating=(1e-6, 0.1))),
    'method': (DEFAULT_METHOD, _describe('Beam model (docs/numerics.md).',
                                         constraints='one of: ' + ', '.join(METHODS))),
    'real_time_factor': (1.0, _describe(
        'Simulated seconds per wall second; 0 = as fast as possible (/clock is published '
        'at every factor).',
        floating=(0.0, 1000.0))),
    'publish_rate': (100.0, _describe(
        'Rate of joint_states, tip/deflection and hub/torque in simulation time, Hz '
        '(at most one output per model step); the control period in lockstep.',
        floating=(0.01, 1e5))),
    'marker_rate': (30.0, _describe(
        'Rate of beam/marker in simulation time, Hz; 0 = off. A viewer needs no more '
        'than its frame rate.', floating=(0.0, 1e5))),
    'clock_rate': (100.0, _describe(
        'Rate of /clock in simulation time, Hz (at every real_time_factor): '
        'the resolution of use_sim_time timers in other nodes.', floating=(1.0, 1e5))),
    'lockstep': (False, _describe(
        'Advance one control period (1 / publish_rate), publish, then wait for the next '
        'velocity or torque command.')),
    'record': ('', _describe('MCAP file to record to; empty = off. Read at start-up.')),
    'max_velocity': (0.0, _describe(
        'Largest accepted hub rate command, rad/s; 0 = derived from the scene (below the first '
        'natural frequency, rate jumps bounded; logged at start-up).',
        floating=(0.0, 1000.0))),
    'max_torque': (0.0, _describe(
        'Largest accepted hub torque command, N m; 0 = derived from the scene (the torque step '
        'that keeps the tip inside the validity limit; logged at start-up).',
        floating=(0.0, 1e4))),
    'command_timeout': (0.0, _describe(
        'Simulation seconds a velocity/torque command is held; then rate 0 / torque 0. '
        '0 = forever.',
        floating=(0.0, 1e6))),
    'frame_id': ('world', _describe('Frame of beam/marker (the hub axis at the origin).')),
    'stop_time': (0.0, _describe(
        'Pause when simulation time reaches this, s; 0 = never. Raise it to resume.',
        floating=(0.0, 1e9))),
    'diagnostics_period': (1.0, _describe('Wall seconds between diagnostics.',
                                          floating=(0.01, 60.0))),
    **control_interfaces.PARAMETERS,
    'allow_scene_change': (True, _describe(
        'Whether `scene` may be set at run time (any peer on the graph can set parameters); '
        'false locks it. Read-only: fixed at start-up.', read_only=True)),
}


# the outputs published at publish_rate (the state of the arm)
STATE_TOPICS = ('joint_states', 'tip/deflection', 'hub/torque', 'truth/joint_states',
                'truth/tip/deflection')


class SimNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs):
        # Overrides are declared as given, then ours are declared again with
        # their descriptors: what is left over was misspelt (public API only).
        super().__init__('sim', automatically_declare_parameters_from_overrides=True, **kwargs)
        self._settings = self._declare_parameters()
        plant = self._startup_plant()
        self.output_taps = []    # f(topic, cdr_bytes, stamp_ns) for every publication
        self.command_taps = []   # f(topic, msg, accepted, reason) for every command
        self._lock = threading.Lock()
        origin_ns = time.time_ns() if self._settings['real_time_factor'] > 0 else 0
        self._engine = Engine(plant, sim_settings.limits(self._settings),
                              self._settings['command_timeout'], origin_ns)
        self._engine.reset_hint = self._reset_name()
        self._pacer = Pacer()
        self._report = StatusReport()
        self._rebuilder = rebuild.Rebuilder()   # builds a changed model beside this one
        self._rebuild_failure = ''    # why the last model change failed (ERROR until the next)
        self._set_back = None         # model parameters to set back after a failed build
        self._swap_held = False       # lockstep: the next period waits for the rebuild
        self._paused = False
        self._step_budget = 0         # steps granted by ~/step while paused
        self.steps_at_reset = 0       # engine steps at the last reset (stopped = paused there)
        self.state_hooks = []         # f() after each state publication, lock held
        self._awaiting = False        # lockstep: published, waiting for a command
        self._connected = False       # lockstep: a controller is there
        self._apply_settings()

        # Publishers count their subscribers (matched events): an output nobody
        # listens to is neither encoded nor published, unless a recorder taps it.
        self._listeners = {}
        self._outputs = {topic: self._output(msg_type, topic) for msg_type, topic in (
            (JointState, 'joint_states'), (Float64, 'tip/deflection'),
            (JointState, 'truth/joint_states'), (Float64, 'truth/tip/deflection'),
            (Float64, 'hub/torque'), (Marker, 'beam/marker'), (ClockMsg, '/clock'),
            (DiagnosticArray, 'diagnostics'))}
        self.intake = IntakeWatch()
        for msg_type, topic, callback in (
                (Float64, 'hub/cmd_velocity', self._on_cmd_velocity),
                (Float64, 'hub/cmd_torque', self._on_cmd_torque),
                (JointTrajectory, 'hub/trajectory', self._on_trajectory)):
            # a trajectory comes as bytes: its size is checked before it is decoded
            self.create_subscription(msg_type, topic, callback, COMMAND_DEPTH,
                                     event_callbacks=self.intake.callbacks(topic),
                                     raw=msg_type is JointTrajectory)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_subscription(UInt32, '~/step', self._on_step, 10)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # Timers run on the steady clock: the node's own clock may follow the
        # /clock it publishes (use_sim_time), which would pace it by itself.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._step_timer = None
        self._diag_timer = None
        self._restart_timers()
        self.recording = self._start_recording()
        # a recording is resimulated one step at a time: record the same arithmetic
        self._engine.several_at_once = self.recording is None
        if not self._settings['lockstep']:
            self._publish_all()
        self._log_start()
        self.control = control_interfaces.attach(self)   # ros2_control, JTC, simulation_interfaces

    # -- start-up -------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        given = set(self.list_parameters([], 0).names)
        unknown = sorted(given - set(PARAMETERS) - set(ROS_PARAMETERS))
        for name in unknown:
            self.undeclare_parameter(name)
        if unknown:
            self.get_logger().warning(f"ignoring unknown parameter(s): {', '.join(unknown)}")
        try:
            for name, (default, descriptor) in PARAMETERS.items():
                if self.has_parameter(name):
                    self.undeclare_parameter(name)
                self.declare_parameter(name, default, descriptor)
        except ParameterException as err:
            self.destroy_node()
            raise StartupError(str(err)) from None
        return {name: self.get_parameter(name).value for name in PARAMETERS}

    def _startup_plant(self):
        problem = sim_settings.check(self._settings)
        if problem is None:
            try:
                return sim_settings.build_plant(self._settings)
            except ValueError as err:     # ParameterError included
                problem = str(err)
        self.destroy_node()
        raise StartupError(problem)

    def _start_recording(self):
        if not self._settings['record']:
            return None
        from flexbeam_sim.nodes.recording import NodeRecording
        from flexbeam_sim.nodes.recording import RecordingError
        try:
            recording = NodeRecording(self, Path(self._settings['record']).expanduser())
        except RecordingError as err:
            self.destroy_node()
            raise StartupError(str(err)) from None
        self.get_logger().info(f'recording to {recording.path}')
        return recording

    def _warn_about_scene(self):
        for warning in self._engine.plant.scene.warnings:
            self.get_logger().warning(f'scene {self._settings["scene"]}: {warning}')

    def _log_start(self):
        self._warn_about_scene()
        s, plant = self._settings, self._engine.plant
        if s['accuracy_target'] > 0.0:
            self.get_logger().info(sim_settings.accuracy_choice(s, plant.scene).describe(
                s['accuracy_target']))
        self.get_logger().info(
            f"simulating {s['scene']} with N = {plant.grid_points}, "
            f'dt = {plant.time_step:g} s, method {plant.method}, '
            f"real-time factor {s['real_time_factor']:g}")
        self.get_logger().info(f'command limits: {self._engine.derived.describe()}')

    # -- parameters at run time -------------------------------------------------------
    def _check_parameters(self, parameters) -> SetParametersResult:
        """Refuse a change with a reason: only cheap checks here (sim/rebuild.py)."""
        changed = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        for name in STARTUP_ONLY:
            if name in changed and changed[name] != self._settings[name]:
                return SetParametersResult(
                    successful=False,
                    reason=f'{name} is read at start-up; restart the node to change it')
        if 'scene' in changed and changed['scene'] != self._settings['scene'] \
                and not self._settings['allow_scene_change']:
            return SetParametersResult(
                successful=False,
                reason='scene changes at run time are locked (allow_scene_change is false)')
        target = self._target_settings()
        candidate = {**target, **changed}
        problem = sim_settings.check(candidate)
        if problem is None and sim_settings.model_changed(target, candidate) \
                and sim_settings.model_changed(self._settings, candidate):
            problem = rebuild.check(candidate)     # the scene and a probe of the plant
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        changed = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        with self._lock:
            # Runs between timer callbacks, hence between model steps.  A model
            # change is built beside the running model and swapped in later
            # (`_take_rebuild`); the other settings take effect now.
            target = self._target_settings()
            candidate = {**target, **changed}
            if not sim_settings.model_changed(self._settings, candidate):
                if self._rebuilder.wanted is not None:
                    self._rebuilder.cancel()
                    self._swap_held = False
                    self.get_logger().info('model change withdrawn: back to the running model')
            elif sim_settings.model_changed(target, candidate) or self._rebuilder.wanted is None:
                self._request_rebuild(candidate)
            deferred = sim_settings.model_keys(self._settings, candidate)
            self._settings.update({k: v for k, v in changed.items() if k not in deferred})
            self._apply_settings(reanchor=bool(set(PACE_SETTINGS) & set(changed)))
            if self.recording is not None:
                self.recording.write_parameters()     # the settings in effect from now
        if {'real_time_factor', 'publish_rate', 'diagnostics_period', 'lockstep'} & set(changed):
            self._restart_timers()

    # -- the model rebuilt beside the running one (rules: sim/rebuild.py) --------------
    def _target_settings(self) -> dict:
        """Give the settings in effect, with the model of the wanted build (if any)."""
        wanted = self._rebuilder.wanted
        if wanted is None:
            return dict(self._settings)
        keys = sim_settings.model_keys(self._settings, wanted.settings)
        return {**self._settings, **{k: wanted.settings[k] for k in keys}}

    def _request_rebuild(self, settings: dict) -> None:
        self._rebuilder.request(settings, self._engine.time)
        self._rebuild_failure = ''
        if self._settings['lockstep'] and (self._awaiting or not self._connected):
            self._swap_held = True         # between periods: the next one waits for it
        self.get_logger().info(
            f'rebuilding the model beside the running one: {rebuild.describe(settings)} '
            f'(asked at t = {self._engine.time:.6f} s)')

    def _take_rebuild(self) -> None:
        """Swap a finished build in, between steps; the caller holds the lock."""
        if self._rebuilder.wanted is None:
            return
        lockstep = self._settings['lockstep'] and self._connected
        if lockstep and not (self._awaiting or self._swap_held):
            return          # within a control period: it swaps at the period's end
        built = self._rebuilder.take()
        if built is None:
            if lockstep:
                self._swap_held = True    # the next period waits for the build
            return
        self._swap_held = False
        wanted = built.request.settings
        keys = sim_settings.model_keys(self._settings, wanted)
        if built.plant is None:
            self._rebuild_failure = f'{rebuild.describe(wanted)}: {built.error}'
            self._set_back = {k: self._settings[k] for k in keys
                              if wanted[k] != self._settings[k]}
            self.get_logger().error(
                f'the model change failed after {built.seconds:.3f} s in the worker: '
                f'{self._rebuild_failure}. The running model goes on '
                f'(N = {self._engine.plant.grid_points}, method {self._engine.plant.method}); '
                f"its parameters are set back: {', '.join(sorted(self._set_back))}")
            self._emit_diagnostics()      # at once: the next report may be a second away
            return
        swap_started = time.perf_counter()
        self._engine.replace_plant(built.plant, built.physics)
        self._settings.update({k: wanted[k] for k in keys})
        self._apply_settings(reanchor=False)   # a stall must show in the pacing figures
        swap = time.perf_counter() - swap_started
        p = self._engine.plant
        self.get_logger().info(
            f'rebuilt the model: N = {p.grid_points}, dt = {p.time_step:g} s, '
            f'method {p.method}, scene {self._settings["scene"]}; built in '
            f'{built.seconds:.3f} s beside the running model (asked at t = '
            f'{built.request.sim_time:.6f} s), took effect at t = {self._engine.time:.6f} s '
            f'(the swap took {swap * 1e3:.1f} ms)')
        self.get_logger().info(f'command limits: {self._engine.derived.describe()}')
        self._warn_about_scene()
        if self.recording is not None:
            self.recording.write_parameters()     # resimulation swaps at this instant

    def _set_back_parameters(self) -> None:
        """After a failed build: the model parameters back to the running model's."""
        values, self._set_back = self._set_back, None
        if not values or self._rebuilder.wanted is not None:
            return          # a newer change is on its way: it says what is wanted
        self.set_parameters([Parameter(name, value=value) for name, value in values.items()])

    def _apply_settings(self, reanchor: bool = True):
        s, engine = self._settings, self._engine
        engine.limits = sim_settings.limits(s)
        engine.timeout = s['command_timeout']
        engine.jtc_options = control_interfaces.jtc_options(s)
        self._outputs_due = OutputSchedule(
            1.0 / s['publish_rate'], 1.0 / s['marker_rate'] if s['marker_rate'] > 0 else math.inf,
            1.0 / s['clock_rate'])
        self._outputs_due.restart(engine.time)
        if not s['lockstep']:
            self._awaiting = self._swap_held = False
        if reanchor:
            self._pacer.reanchor(engine.time)

    # -- clock ----------------------------------------------------------------------
    def _restart_timers(self):
        for timer in (self._step_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        period = timer_period(self._settings['real_time_factor'],
                              self._outputs_due.publish_period)
        self._step_timer = self.create_timer(period, self._tick, clock=self._steady)
        self._diag_timer = self.create_timer(self._settings['diagnostics_period'],
                                             self._publish_diagnostics, clock=self._steady)

    def _tick(self):
        with self._lock:
            self._run()
        if self._set_back is not None:
            self._set_back_parameters()     # outside the lock: the callbacks take it

    def _run(self):
        """Advance as far as is due now; the caller holds the lock."""
        self._take_rebuild()        # between steps: a finished build takes over here
        engine, s = self._engine, self._settings
        if engine.fault is not None:
            return
        self._hear_new_listeners()
        if s['lockstep'] and not self._connected and self._controller_present():
            self._connected = True
            self._publish_all()
            self._awaiting = True
        if self._holding_text():
            self._pacer.reanchor(engine.time)    # no backlog accrues while held
            return
        dt, rtf = engine.plant.time_step, s['real_time_factor']
        due = self._pacer.due(engine.time, dt, rtf, s['stop_time'])
        if self._paused:
            due = min(due, self._step_budget)
        if due <= 0:
            return
        self._advance(due, time.perf_counter() + BATCH_BUDGET)
        if engine.fault is None:
            dropped = self._pacer.settle(engine.time, dt, rtf)
            if dropped:
                self.get_logger().warning(
                    f'cannot keep up with real-time factor {rtf:g}: dropped {dropped:.3f} s '
                    f'of simulation time (see diagnostics)', throttle_duration_sec=5.0)
        self._take_rebuild()        # lockstep: a period that just ended swaps here

    def _controller_present(self) -> bool:
        commands = self.count_publishers(self.resolve_topic_name('hub/cmd_velocity')) \
            + self.count_publishers(self.resolve_topic_name('hub/cmd_torque'))
        # the matched counts, not a graph query: they are what _emit publishes by
        return commands > 0 and all(self._listeners[t] > 0
                                    for t in ('joint_states', 'tip/deflection'))

    def _advance(self, count: int, deadline: float) -> None:
        """
        Take up to `count` steps, one stop to the next (sim/schedule.py).

        Each call to the engine ends at a stop (or at `count`), so it can
        take the steps between as one product; the wall deadline is looked
        at only there, so a run at real_time_factor 0 cuts the same calls
        every time.
        """
        engine = self._engine
        dt = engine.plant.time_step
        clock = time.perf_counter
        state, marker = self._landing()
        while count > 0:
            steps = min(count, self._outputs_due.steps_to_stop(engine.time, dt, state, marker))
            start = engine.plant.state.step
            if not engine.advance(steps):
                # the steps before the one that left validity were valid
                self._publish_clock(start, engine.plant.state.step - 1)
                self._step_budget = 0
                self._on_fault()
                return
            count -= steps
            if self._paused:
                self._step_budget -= steps
            if self._publish_due(start) and self._settings['lockstep']:
                self._awaiting = True
                return
            if clock() > deadline:
                return

    def _landing(self) -> tuple[bool, bool]:
        """
        Which output instants (state, marker) a batch must stop at.

        Those of an output someone takes; the others are only rescheduled
        where the batch lands, so they do not cut a held stretch into more
        products.  With neither taken and no products to take (the engine
        steps one by one), the state instants, so that the wall deadline
        is looked at as often as when the state is taken.
        """
        wanted = self._wanted
        landing = (self._settings['lockstep'] or any(wanted(t) for t in STATE_TOPICS),
                   wanted('beam/marker'))
        if not any(landing) and not self._engine.takes_products:
            return True, False
        return landing

    # -- outputs --------------------------------------------------------------------
    def _output(self, msg_type, topic: str):
        self._listeners[topic] = 0

        def matched(info, topic=topic):
            self._listeners[topic] = info.current_count

        return self.create_publisher(msg_type, topic, 10, event_callbacks=PublisherEventCallbacks(
            matched=matched))

    def _hear_new_listeners(self) -> None:
        """
        Look for subscribers on the outputs that have none, before a batch.

        The matched event reaches the node through the executor, after the
        match itself: a batch that starts in between would leave a new
        subscriber without its first messages.  Outputs that have
        subscribers are not asked (their losses come by the event).
        """
        for topic, count in self._listeners.items():
            if count == 0:
                self._listeners[topic] = self._outputs[topic].get_subscription_count()

    def _wanted(self, topic: str) -> bool:
        """Tell whether an output has a subscriber or a tap, i.e. is worth encoding."""
        return self._listeners[topic] > 0 or bool(self.output_taps)

    def _emit(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """Every publication goes through here (a recorder taps it); data is CDR bytes."""
        if self._listeners[topic]:
            self._outputs[topic].publish(data)
        for tap in self.output_taps:
            tap(topic, data, stamp_ns)

    def _publish_due(self, start: int) -> bool:
        """
        Publish what is due after a call that started at step `start`.

        First /clock at each of its instants the call passed, then the
        outputs of the step it stopped at; True if the state outputs were due.
        """
        engine = self._engine
        self._publish_clock(start, engine.plant.state.step)
        state, marker = self._outputs_due.due(engine.time, engine.plant.time_step)
        if state or marker:
            self._publish(state, marker, False)
        return state

    def _publish_clock(self, start: int, end: int) -> None:
        """Publish /clock at each of its instants in steps (start, end]."""
        engine = self._engine
        steps = self._outputs_due.clock_steps(start, end, engine.plant.time_step,
                                              engine.time_at)
        if self._wanted('/clock'):
            for step in steps:
                ns = engine.stamp_ns(step)
                self._emit('/clock', messages.clock(ns), ns)

    def _publish_all(self) -> None:
        """Publish every output now (at start-up and after a reset)."""
        self._hear_new_listeners()
        self._publish(True, math.isfinite(self._outputs_due.marker_period), True)

    def _publish(self, state: bool, marker: bool, clock: bool) -> None:
        engine, wanted = self._engine, self._wanted
        plant = engine.plant
        ns = engine.stamp_ns()
        if clock:
            if wanted('/clock'):
                self._emit('/clock', messages.clock(ns), ns)
            self._outputs_due.clock_sent(engine.time)
        if state:
            torque = plant.hub_torque
            sensed = plant
            if engine.sensors is not None:
                sensed = engine.measurement()
                if wanted('truth/joint_states'):
                    self._emit('truth/joint_states', messages.joint_state(
                        ns, plant.hub_angle, plant.hub_rate, torque), ns)
                if wanted('truth/tip/deflection'):
                    self._emit('truth/tip/deflection',
                               messages.float64(plant.tip_deflection), ns)
            if wanted('joint_states'):
                self._emit('joint_states', messages.joint_state(
                    ns, sensed.hub_angle, sensed.hub_rate, torque), ns)
            if wanted('tip/deflection'):
                self._emit('tip/deflection', messages.float64(sensed.tip_deflection), ns)
            if wanted('hub/torque'):
                self._emit('hub/torque', messages.float64(torque), ns)
            self._outputs_due.state_sent(engine.time)
            for hook in self.state_hooks:
                hook()
        if marker:
            if wanted('beam/marker'):
                x, v = plant.beam_shape()
                self._emit('beam/marker', messages.beam_marker(
                    ns, self._settings['frame_id'], plant.hub_angle, plant.beam.hub_radius,
                    x, v), ns)
            self._outputs_due.marker_sent(engine.time)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            self._emit_diagnostics()

    def _emit_diagnostics(self) -> None:
        s = self._settings
        wanted = self._rebuilder.wanted
        statuses = self._report.statuses(self._engine, self._pacer, StatusSettings(
            s['real_time_factor'], s['stop_time'], s['publish_rate'], s['scene'],
            self._reset_name(), self._holding_text(),
            rebuild.describe(wanted.settings) if wanted is not None else '',
            self._rebuilder.seconds_wanted(), self._rebuild_failure))
        statuses.append(self.intake.status())
        if self.recording is not None:
            statuses.append(self.recording.status())
        name, ns = self.get_name(), self._engine.stamp_ns()
        self._emit('diagnostics', messages.diagnostics(ns, [
            messages.diagnostic_status(f'{name}: {st.part}', LEVELS[st.level], st.message,
                                       st.values)
            for st in statuses]), ns)

    # -- faults and reset -------------------------------------------------------------
    def _reset_name(self) -> str:
        return f'{self.get_fully_qualified_name()}/reset'

    def _on_fault(self) -> None:
        engine = self._engine
        self.get_logger().error(
            f'stopped at t = {engine.time:.4f} s: {engine.fault}. The state is no longer '
            f'published. To restart: ros2 service call {self._reset_name()} std_srvs/srv/Trigger')
        # publish at once: waiting for the diagnostics timer would hide the stop
        self._emit_diagnostics()

    def _on_reset(self, request, response):
        response.success = True
        response.message = self.reset_simulation()
        return response

    def reset_simulation(self) -> str:
        """Reset the arm (module docstring); the outcome in words."""
        with self._lock:
            self.steps_at_reset = self._engine.steps
            fault = self._engine.fault
            self._engine.command(RESET)
            self._apply_settings()
            self._note_command('reset', Empty(), True, '')   # so a recording can replay it
            if not self._settings['lockstep'] or self._connected:
                self._publish_all()
                self._awaiting = self._settings['lockstep']
        message = ('reset: hub at 0 rad and at rest, beam undeformed, velocity 0'
                   + (f' (cleared: {fault})' if fault else ''))
        self.get_logger().info(message)
        return message

    # -- pause, step, lockstep ---------------------------------------------------------
    def _holding_text(self) -> str:
        """Say why the node does not advance now ('' if it does)."""
        if self._paused and self._step_budget <= 0:
            return 'paused (~/pause)'
        if self._settings['lockstep']:
            if not self._connected:
                return 'lockstep: waiting for a controller'
            if self._swap_held:
                return 'lockstep: waiting for the model rebuild'
            if self._awaiting:
                return 'lockstep: waiting for the next command'
        return ''

    def _on_pause(self, request, response):
        response.success = True
        response.message = self.set_paused(bool(request.data))
        return response

    def set_paused(self, paused: bool) -> str:
        """Pause or resume (steps granted and not taken are dropped); the outcome in words."""
        with self._lock:
            self._paused = paused
            self._step_budget = 0
            self._pacer.reanchor(self._engine.time)
        message = (f'paused at t = {self._engine.time:.6f} s' if paused
                   else f'resumed at t = {self._engine.time:.6f} s')
        self.get_logger().info(message)
        return message

    @property
    def paused(self) -> bool:
        return self._paused

    def grant_steps(self, count: int) -> int:
        """While paused, grant `count` more steps; return the steps still granted (lock held)."""
        self._step_budget += count
        return self._step_budget

    def _on_step(self, msg: UInt32) -> None:
        with self._lock:
            if not self._paused:
                self.get_logger().warning(
                    f'{self.resolve_topic_name("~/step")}: ignored, the node is not paused '
                    f'(call {self.get_fully_qualified_name()}/pause with data: true first)',
                    throttle_duration_sec=1.0)
                return
            self.grant_steps(int(msg.data))

    # -- commands -----------------------------------------------------------------
    def _on_cmd_velocity(self, msg: Float64) -> None:
        self._command('hub/cmd_velocity', msg, VELOCITY, msg.data)

    def _on_cmd_torque(self, msg: Float64) -> None:
        self._command('hub/cmd_torque', msg, TORQUE, msg.data)

    def _on_trajectory(self, data: bytes) -> None:
        msg = control_interfaces.decode_trajectory(data)
        if isinstance(msg, str):        # too large to decode: refused by its size
            self._refuse('hub/trajectory', JointTrajectory(), msg)
            return
        self._command('hub/trajectory', msg, TRAJECTORY, msg,
                      messages.nanoseconds(msg.header.stamp))

    def _refuse(self, topic, msg, reason: str) -> None:
        with self._lock:
            self._engine.refused += 1
            self._engine.last_refusal = f'{topic}: {reason}'
            self.get_logger().warning(f'refused {topic}: {reason}', throttle_duration_sec=1.0)
            self._note_command(topic, msg, False, reason)

    def _command(self, topic, msg, kind, value, stamp_ns=0) -> str:
        """Hand a command to the engine; '' if accepted, else the reason it was refused."""
        with self._lock:
            return self.command_locked(topic, msg, kind, value, stamp_ns)

    def command_locked(self, topic, msg, kind, value, stamp_ns=0) -> str:
        """`_command` for a caller that holds the lock (a state hook)."""
        try:
            self._engine.command(kind, value, stamp_ns)
        except CommandRefused as err:
            self.get_logger().warning(f'refused {topic}: {err}', throttle_duration_sec=1.0)
            self._note_command(topic, msg, False, str(err))
            return str(err)
        self._note_command(topic, msg, True, '')
        if kind in (VELOCITY, TORQUE) and self._awaiting:
            self._awaiting = False     # lockstep: the next period starts now
            self._run()
        return ''

    @property
    def lock(self) -> threading.Lock:
        return self._lock

    @property
    def settings(self) -> dict:
        return self._settings

    def _note_command(self, topic, msg, accepted: bool, reason: str) -> None:
        """Every command's outcome goes through here (a recorder taps it)."""
        for tap in self.command_taps:
            tap(topic, msg, accepted, reason)

    def destroy_node(self):
        control = getattr(self, 'control', None)
        if control is not None:
            control.close()
        rebuilder = getattr(self, '_rebuilder', None)
        if rebuilder is not None:
            rebuilder.cancel()      # a build still running is discarded when it ends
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


def main(args=None) -> int:
    """`sim [--record FILE] [--ros-args ...]`; --record is the `record` parameter."""
    args = list(sys.argv if args is None else args)
    flags = arguments.parser('sim', 'The flexible beam on its hub, simulated as a ROS 2 node.')
    flags.add_argument('--record', metavar='FILE', help='MCAP file to record to (the record '
                       'parameter); it must not exist')
    record = arguments.parse(flags, args).record
    if record == '':            # --record= : argparse takes the empty name
        print('sim: error: --record needs a file name', file=sys.stderr, flush=True)
        return 2
    stop = init_stoppable(args)     # SIGINT/SIGTERM: stop between callbacks
    overrides = [Parameter('record', value=record)] if record else []
    try:
        node = SimNode(parameter_overrides=overrides)
    except StartupError as err:
        rclpy.logging.get_logger('sim').fatal(f'cannot start: {err}')
        rclpy.try_shutdown()
        return 1
    executor = events_executor()
    executor.add_node(node)
    try:
        spin_until(executor, stop)
    finally:
        executor.shutdown()
        node.destroy_node()     # closes the recording: summary written
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
