"""
The `sim` node: the flexible beam on its hub, stepped in (scaled) real time.

Wiring around `flexbeam_sim.sim.simulator.Simulator`, the ROS-free
simulator that in-process users step too: parameters, timers, publishers,
subscriptions and services go to it; it holds the engine (the drive rules
and refusals, flexbeam_sim/sim/engine.py), the tick state machine (pacing,
lockstep, pause and step, stop_time, the fault) and the rebuild swap, and
publishes by the outputs table (flexbeam_sim/sim/outputs.py) through
`_emit`.  docs/architecture.md describes the layers.

Topics (relative names; SI units):

- subscribes ``hub/cmd_velocity`` (std_msgs/Float64, rad/s), ``hub/cmd_torque``
  (std_msgs/Float64, N m), ``hub/trajectory`` (trajectory_msgs/JointTrajectory,
  joint ``hub``, started at ``header.stamp``) on a node and thread of their own
  (``<name>_commands``, nodes/intake.py), which count what they miss;
- publishes at ``publish_rate`` (simulation time) ``joint_states`` (position,
  velocity, effort = hub torque), ``tip/deflection`` and ``hub/torque``
  (std_msgs/Float64); at ``marker_rate`` ``beam/marker``
  (visualization_msgs/Marker LINE_STRIP of the deformed beam in
  ``frame_id``); at ``clock_rate`` ``/clock`` (at every ``real_time_factor``);
  with a scene's ``sensors`` (flexbeam_sim/sim/sensors.py) the angle, rate
  and tip deflection on those topics are the measured ones, and the true
  state is published beside them on ``truth/joint_states`` and
  ``truth/tip/deflection``; ``/diagnostics`` every ``diagnostics_period`` wall
  seconds (clock, drive, model and graph status, named by the node's full
  name; a refused command raises a WARN there and a throttled warning in
  the log); ``robot_description`` (latched) and, on ``joint_states``, the
  beam's ``beam_segments`` bend and stretch joints after the hub
  (flexbeam_sim/sim/description.py).  Each output is computed only at the
  instants it is published, and only while something subscribes to it
  or a recording taps it; it goes out as CDR bytes (nodes/messages.py).
- service ``~/reset`` (std_srvs/Trigger): hub back to angle 0 at rest, beam
  undeformed, velocity drive at 0; clears a validity fault.
- service ``~/pause`` (std_srvs/SetBool): true pauses, false resumes;
  topic ``~/step`` (std_msgs/UInt32): while paused, advance that many model
  steps (outputs at their usual instants), then pause again.
- ``joint_commands`` (topic_based_ros2_control), the FollowJointTrajectory
  action and the simulation_interfaces services: nodes/control_interfaces.py,
  attached at start-up.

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
carries the simulation clock, the stamp of every output (unless
``publish_clock`` is false); a node with ``use_sim_time:=true`` sees time
go forward with it, but only at the /clock messages it takes: at factor 0
its timers miss periods (docs/ros_usage.md says what holds).  After a
validity fault the model stops, reports ERROR (and why)
and waits for ``~/reset``; as a real driver does, the clock runs on (in
real time at factor 0) and the outputs go on at their rates, carrying the
last valid state.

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

from pathlib import Path
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.nodes import arguments
from flexbeam_sim.nodes import control_interfaces
from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.graph import DuplicateWatch
from flexbeam_sim.nodes.intake import CommandIntake
from flexbeam_sim.nodes.intake import IntakeWatch
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.nodes.spinning import events_executor
from flexbeam_sim.nodes.spinning import init_stoppable
from flexbeam_sim.nodes.spinning import spin_until
from flexbeam_sim.sim import description
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.outputs import OUTPUTS
from flexbeam_sim.sim.pacing import timer_period
from flexbeam_sim.sim.simulator import LateCommand
from flexbeam_sim.sim.simulator import SettingsError
from flexbeam_sim.sim.simulator import Simulator
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty
from std_msgs.msg import Float64
from std_msgs.msg import String
from std_msgs.msg import UInt32
from std_srvs.srv import SetBool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

# Declared by rclpy itself; any other parameter not in PARAMETERS is a typo.
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
LEVELS = {0: messages.OK, 1: messages.WARN, 2: messages.ERROR}
# the message class of each type the outputs table names
MESSAGE_TYPES = {'sensor_msgs/msg/JointState': JointState, 'std_msgs/msg/Float64': Float64,
                 'visualization_msgs/msg/Marker': Marker, 'rosgraph_msgs/msg/Clock': ClockMsg,
                 'diagnostic_msgs/msg/DiagnosticArray': DiagnosticArray}
# Settings whose change restarts the timers (their periods follow them).
TIMER_SETTINGS = ('real_time_factor', 'publish_rate', 'diagnostics_period', 'lockstep')


class StartupError(RuntimeError):
    """The node cannot start with the given parameters; the message says why."""


# The settings of sim/settings.py, declared as ROS parameters with their ranges, and
# the controller interfaces' own (nodes/control_interfaces.py).
PARAMETERS = {**{name: (s.default, _describe(s.text, floating=s.floating, integer=s.integer,
                                             read_only=s.read_only, constraints=s.constraints))
                 for name, s in sim_settings.SETTINGS.items()},
              **control_interfaces.PARAMETERS}


class _Log:
    """The simulator's log on the node's logger."""

    def __init__(self, logger):
        self._logger = logger

    def info(self, text: str) -> None:
        self._logger.info(text)

    def warning(self, text: str, throttle: float = 0.0) -> None:
        if throttle:
            self._logger.warning(text, throttle_duration_sec=throttle)
        else:
            self._logger.warning(text)

    def error(self, text: str) -> None:
        self._logger.error(text)


class SimNode(Node):
    """See the module docstring; `rebuilder` builds changed models (sim/rebuild.py)."""

    def __init__(self, *, rebuilder=None, **kwargs):
        # Overrides are declared as given, then ours are declared again with
        # their descriptors: what is left over was misspelt (public API only).
        super().__init__('sim', automatically_declare_parameters_from_overrides=True, **kwargs)
        settings = self._declare_parameters()
        self.output_taps = []    # f(topic, cdr_bytes, stamp_ns) for every publication
        self.command_taps = []   # f(topic, msg, accepted, reason) for every command
        self.lock = threading.Lock()
        self.steps_at_reset = 0     # engine steps at the last reset (stopped = paused there)
        # the node's own parameters beside the simulator's settings
        self._control_settings = {name: settings.pop(name)
                                  for name in control_interfaces.PARAMETERS}
        self._controller_left = False   # a command publisher went since the last tick
        self._wake_pending = False      # a wake-up asked for a tick that has not run yet
        origin_ns = time.time_ns() if settings['real_time_factor'] > 0 else 0
        try:
            sim = self.simulator = Simulator(settings, rebuilder=rebuilder, origin_ns=origin_ns)
        except SettingsError as err:
            self.destroy_node()
            raise StartupError(str(err)) from None
        sim.engine.reset_hint = self._reset_name()
        sim.log = _Log(self.get_logger())
        sim.wanted = self._wanted
        sim.sinks.append(self._on_output)
        sim.on_fault.append(self._on_fault)
        sim.urgent.append(self._emit_diagnostics)
        sim.before_tick.append(self._look_around)
        self.state_hooks = sim.after_state    # f() after each state publication, lock held

        # Publishers count their subscribers (matched events): an output nobody
        # listens to is neither encoded nor published, unless a recorder taps it.
        self.listeners = {}
        self.output_publishers = {o.name: self._output(MESSAGE_TYPES[o.message], o)
                                  for o in OUTPUTS
                                  if o.name != '/clock' or sim.settings['publish_clock']}
        # latched as robot_state_publisher's: a viewer started later still gets it
        self._description_pub = self.create_publisher(String, 'robot_description', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._description = self._description_for = None
        self._description_lock = threading.Lock()
        self._publish_description(wait=True)
        sim.on_settings.append(self._publish_description)     # after a rebuild swap
        self._duplicates = DuplicateWatch(self.get_fully_qualified_name())
        # a trajectory comes as bytes: its size is checked before it is decoded
        commands = ((Float64, 'hub/cmd_velocity', self._on_cmd_velocity, False),
                    (Float64, 'hub/cmd_torque', self._on_cmd_torque, False),
                    (JointTrajectory, 'hub/trajectory', self._on_trajectory, True))
        self.intake = IntakeWatch([topic for _, topic, _, _ in commands], lambda topic: [
            p.qos_profile for p in self.get_publishers_info_by_topic(
                self.resolve_topic_name(topic))])
        self._commands = None
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_subscription(UInt32, '~/step', self._on_step, 10)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # Timers run on the steady clock: the node's own clock may follow the
        # /clock it publishes (use_sim_time), which would pace it by itself.
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._step_timer = None
        self._diag_timer = None
        self._restart_timers()
        self.recording = self._start_recording()
        # a recording is resimulated one step at a time: record the same arithmetic
        sim.engine.several_at_once = self.recording is None
        if not sim.settings['lockstep']:
            self._hear_new_listeners()
            sim.start()
        self._log_start()
        self.control = control_interfaces.attach(self)   # ros2_control, JTC, simulation_interfaces
        # last: commands come on a thread of their own from here on (nodes/intake.py)
        self._commands = CommandIntake(self, self.intake, commands,
                                       matched=self._on_command_peers)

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

    def _start_recording(self):
        if not self.simulator.settings['record']:
            return None
        from flexbeam_sim.nodes.recording import NodeRecording
        from flexbeam_sim.nodes.recording import RecordingError
        try:
            recording = NodeRecording(self, Path(self.simulator.settings['record']).expanduser())
        except RecordingError as err:
            self.destroy_node()
            raise StartupError(str(err)) from None
        self.simulator.on_settings.append(recording.write_parameters)
        self.get_logger().info(f'recording to {recording.path}')
        return recording

    def _log_start(self):
        sim = self.simulator
        sim.warn_about_scene()
        s, plant = sim.settings, sim.engine.plant
        if s['accuracy_target'] > 0.0:
            self.get_logger().info(sim_settings.accuracy_choice(s, plant.scene).describe(
                s['accuracy_target']))
        self.get_logger().info(
            f"simulating {s['scene']} with N = {plant.grid_points}, "
            f'dt = {plant.time_step:g} s, method {plant.method}, '
            f"real-time factor {s['real_time_factor']:g}")
        self.get_logger().info(f'command limits: {sim.engine.derived.describe()}')

    # -- parameters at run time (the rules: sim/simulator.py, sim/rebuild.py) ----------
    def _check_parameters(self, parameters) -> SetParametersResult:
        """Refuse a change with a reason: only cheap checks here (sim/rebuild.py)."""
        changed = {p.name: p.value for p in parameters if p.name in sim_settings.SETTINGS}
        problem = self.simulator.check_change(changed)
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        changed = {p.name: p.value for p in parameters if p.name in sim_settings.SETTINGS}
        with self.lock:
            self._control_settings.update({p.name: p.value for p in parameters
                                           if p.name in control_interfaces.PARAMETERS})
            # runs between timer callbacks, hence between model steps
            self.simulator.change(changed)
            if set(TIMER_SETTINGS) & set(changed):
                self._restart_timers()      # under the lock: other threads follow the timer
            self._follow_locked(wake=True)

    # -- clock ----------------------------------------------------------------------
    def _restart_timers(self):
        for timer in (self._step_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        sim = self.simulator
        period = timer_period(sim.settings['real_time_factor'], sim.schedule.publish_period)
        self._step_timer = self.create_timer(period, self._tick, clock=self.steady_clock)
        self._diag_timer = self.create_timer(sim.settings['diagnostics_period'],
                                             self._publish_diagnostics, clock=self.steady_clock)

    def _tick(self):
        with self.lock:
            self._wake_pending = False      # this tick is the look a wake-up asked for
            self.simulator.tick()
            set_back = self.simulator.take_set_back()
            self._follow_locked()
        if set_back:        # outside the lock: the callbacks take it
            self.set_parameters([Parameter(name, value=value)
                                 for name, value in set_back.items()])

    def _follow(self, wake: bool = False) -> None:
        """
        Stop the stepping timer while the simulator is idle; start it again after an event.

        Idle (lockstep waiting for a command, paused, at stop_time) the node
        waits for the event itself instead of polling; every callback that
        can end the wait ends with this (`wake`: look at once, as for a
        new peer, whose effect only a tick sees).
        """
        with self.lock:
            self._follow_locked(wake)

    def _follow_locked(self, wake: bool = False) -> None:
        """
        `_follow` for a caller that holds the lock.

        Under the lock that every change of the simulator's state takes:
        commands come on the intake's thread and the control node's, and a
        tick that found the simulator idle must not stop the timer after a
        command on another thread has started a period that needs it (nor
        stop it before the look a wake-up asked for).
        """
        timer = self._step_timer
        if timer is None:
            return
        if wake:
            self._wake_pending = True
        if self.simulator.idle and not self._wake_pending:
            if not timer.is_canceled():
                timer.cancel()
        elif timer.is_canceled():
            timer.reset()

    def _look_around(self) -> None:
        """Before a tick advances: new subscribers, and in lockstep the controller."""
        self._hear_new_listeners()
        sim = self.simulator
        if not sim.settings['lockstep']:
            return
        if self._controller_left and sim.connected:
            sim.disconnect()    # a controller that takes its place is offered the state again
        self._controller_left = False
        if not sim.connected and self._controller_present():
            sim.connect()

    def _on_command_peers(self, left: int) -> None:
        """Hear command publishers come or go (`left` of them went: a controller exited)."""
        if left > 0:
            with self.lock:     # on the intake's thread; a tick reads and clears it
                self._controller_left = True
        self._follow(wake=True)     # lockstep may wait for this publisher

    def _controller_present(self) -> bool:
        # the matched counts, not a graph query: the outputs' are what _emit publishes by
        # (events, and a poll of those that have none), the commands' as the middleware
        # has them now (their event may still be on its way, or summed with another)
        commands = sum(self._commands.publisher_count(t)
                       for t in ('hub/cmd_velocity', 'hub/cmd_torque'))
        return commands > 0 and all(self.listeners[t] > 0
                                    for t in ('joint_states', 'tip/deflection'))

    # -- outputs --------------------------------------------------------------------
    def _output(self, msg_type, output):
        topic = output.name
        self.listeners[topic] = 0

        def matched(info, topic=topic):
            self.listeners[topic] = info.current_count
            self._follow(wake=True)     # lockstep may wait for this subscriber

        return self.create_publisher(msg_type, output.topic, 10,
                                     event_callbacks=PublisherEventCallbacks(matched=matched))

    def _hear_new_listeners(self) -> None:
        """
        Look for subscribers on the outputs that have none, before a batch.

        The matched event reaches the node through the executor, after the
        match itself: a batch that starts in between would leave a new
        subscriber without its first messages.  Outputs that have
        subscribers are not asked (their losses come by the event).
        """
        for topic, count in self.listeners.items():
            if count == 0:
                self.listeners[topic] = self.output_publishers[topic].get_subscription_count()

    def _wanted(self, topic: str) -> bool:
        """Tell whether an output has a subscriber or a tap, i.e. is worth encoding."""
        if topic not in self.listeners:
            return False        # not published at all (/clock with publish_clock false)
        return self.listeners[topic] > 0 or bool(self.output_taps)

    def _on_output(self, output, stamp_ns: int, values: tuple) -> None:
        self._emit(output.name, messages.encode(output.message, stamp_ns, values,
                                                self.simulator.settings['frame_id']), stamp_ns)

    def _emit(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """Every publication goes through here (a recorder taps it); data is CDR bytes."""
        if self.listeners[topic]:
            self.output_publishers[topic].publish(data)
        for tap in self.output_taps:
            tap(topic, data, stamp_ns)

    def _publish_diagnostics(self) -> None:
        self._look_for_duplicates()     # a graph query: outside the lock
        if self.simulator.settings['lockstep'] and not self.simulator.connected:
            # a controller's matched events wake the node when it comes; this timer
            # never stops, so a wake-up lost on the way costs one period at most
            self._follow(wake=True)
        with self.lock:
            self._emit_diagnostics()

    def _emit_diagnostics(self) -> None:
        statuses = self.simulator.statuses()
        statuses.append(self.intake.status())
        if self.recording is not None:
            statuses.append(self.recording.status())
        # the full name, as diagnostic_updater with use_fqn: two arms are both 'sim'
        name, ns = self.get_fully_qualified_name(), self.simulator.engine.stamp_ns()
        statuses.append(self._duplicates.status())
        self._emit('diagnostics', messages.diagnostics(ns, [
            messages.diagnostic_status(f'{name}: {st.part}', LEVELS[st.level], st.message,
                                       st.values)
            for st in statuses]), ns)

    def _publish_description(self, wait: bool = False) -> None:
        """
        Publish robot_description for the running scene, if it changed (latched).

        xacro takes about a tenth of a second (docs/ros_usage.md): after a
        model swap it runs in a thread of its own, so the steps go on.
        """
        scene = self.simulator.engine.plant.scene
        if self._description_for is not None and self._description_for[0] is scene:
            return      # the same scene (a setting other than the model changed)
        wanted = self._description_for = (scene, self.simulator.settings['beam_segments'])

        def make():
            urdf = description.robot_description(*wanted)
            with self._description_lock:
                if wanted is not self._description_for or urdf == self._description:
                    return      # a newer scene is on its way, or nothing changed
                self._description = urdf
                try:
                    self._description_pub.publish(String(data=urdf))
                except RuntimeError:    # the node was destroyed meanwhile
                    pass

        if wait:
            make()
        else:
            threading.Thread(target=make, daemon=True).start()

    def _look_for_duplicates(self) -> None:
        line = self._duplicates.look(self.get_node_names_and_namespaces())
        if line is not None and self._duplicates.others:
            self.get_logger().error(line)
        elif line is not None:
            self.get_logger().info(line)

    # -- faults and reset -------------------------------------------------------------
    def _reset_name(self) -> str:
        return f'{self.get_fully_qualified_name()}/reset'

    def _on_fault(self) -> None:
        engine = self.simulator.engine
        self.get_logger().error(
            f'stopped at t = {engine.time:.4f} s: {engine.fault}. The clock runs on and the '
            f'last valid state is published, frozen. To restart: '
            f'ros2 service call {self._reset_name()} std_srvs/srv/Trigger')
        # publish at once: waiting for the diagnostics timer would hide the stop
        self._emit_diagnostics()

    def _on_reset(self, request, response):
        response.success = True
        response.message = self.reset_simulation()
        return response

    def reset_simulation(self) -> str:
        """Reset the arm (module docstring); the outcome in words."""
        with self.lock:
            self.steps_at_reset = self.simulator.engine.steps
            fault = self.simulator.engine.fault
            self._hear_new_listeners()
            # noted before the reset state goes out, so a recording can replay it
            self.simulator.reset(note=lambda: self._note_command('reset', Empty(), True, ''))
        self._follow(wake=True)
        message = ('reset: hub at 0 rad and at rest, beam undeformed, velocity 0'
                   + (f' (cleared: {fault})' if fault else ''))
        self.get_logger().info(message)
        return message

    # -- pause, step --------------------------------------------------------------------
    def _on_pause(self, request, response):
        response.success = True
        response.message = self.set_paused(bool(request.data))
        return response

    def set_paused(self, paused: bool) -> str:
        """Pause or resume (steps granted and not taken are dropped); the outcome in words."""
        with self.lock:
            self.simulator.pause(paused)
            t = self.simulator.time
        self._follow(wake=True)
        message = f'paused at t = {t:.6f} s' if paused else f'resumed at t = {t:.6f} s'
        self.get_logger().info(message)
        return message

    @property
    def paused(self) -> bool:
        return self.simulator.paused

    def grant_steps(self, count: int) -> int:
        """While paused, grant `count` more steps; return the steps still granted (lock held)."""
        self.simulator.grant(count)
        self._follow_locked(wake=True)
        return self.simulator.step_budget

    def _on_step(self, msg: UInt32) -> None:
        with self.lock:
            if not self.simulator.grant(msg.data):
                self.get_logger().warning(
                    f'{self.resolve_topic_name("~/step")}: ignored, the node is not paused '
                    f'(call {self.get_fully_qualified_name()}/pause with data: true first)',
                    throttle_duration_sec=1.0)
        self._follow(wake=True)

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
        with self.lock:
            self.simulator.engine.refused += 1
            self.simulator.engine.last_refusal = f'{topic}: {reason}'
            self.get_logger().warning(f'refused {topic}: {reason}', throttle_duration_sec=1.0)
            self._note_command(topic, msg, False, reason)

    def _command(self, topic, msg, kind, value, stamp_ns=0) -> str:
        """Hand a command to the simulator; '' if accepted, else the reason it was refused."""
        with self.lock:
            return self.command_locked(topic, msg, kind, value, stamp_ns)

    def command_locked(self, topic, msg, kind, value, stamp_ns=0) -> str:
        """`_command` for a caller that holds the lock (a state hook)."""
        try:
            self.simulator.command(kind, value, stamp_ns, note=lambda accepted, reason:
                                   self._note_command(topic, msg, accepted, reason))
        except LateCommand as err:
            self.get_logger().info(f'refused {topic}: {err}', throttle_duration_sec=1.0)
            return str(err)
        except CommandRefused as err:
            self.get_logger().warning(f'refused {topic}: {err}', throttle_duration_sec=1.0)
            return str(err)
        finally:
            self._follow_locked()   # a period it released has run; a paced one goes on at ticks
        return ''

    def _note_command(self, topic, msg, accepted: bool, reason: str) -> None:
        """Every command's outcome goes through here (a recorder taps it)."""
        for tap in self.command_taps:
            tap(topic, msg, accepted, reason)

    def destroy_node(self):
        commands = getattr(self, '_commands', None)
        if commands is not None:
            commands.close()
        control = getattr(self, 'control', None)
        if control is not None:
            control.close()
        simulator = getattr(self, 'simulator', None)
        if simulator is not None:
            simulator.rebuilder.cancel()      # a build still running is discarded when it ends
        recording = getattr(self, 'recording', None)
        if recording is not None and not recording.closed:
            with self.lock:
                recording.close()
            if self.context.ok():   # after Ctrl-C / SIGTERM rosout is gone
                self.get_logger().info(f'recording closed: {recording.path}')
        return super().destroy_node()

    # -- for tests and tools ------------------------------------------------------------
    @property
    def simulation_time(self) -> float:
        return self.simulator.engine.time

    @property
    def engine(self):
        return self.simulator.engine

    @property
    def settings(self) -> dict:
        """Give the settings in effect and the node's own parameters (read only)."""
        return {**self.simulator.settings, **self._control_settings}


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
