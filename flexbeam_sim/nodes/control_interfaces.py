"""
The sim node driven by the ROS controller stack: ros2_control, JTC's action, simulation_interfaces.

Attached to the `sim` node by `attach(sim)`; what it needs of the node is
small: ``lock``, ``engine``, ``settings``, ``command_locked`` (a command by
kind, '' or the reason it was refused), ``set_paused``, ``paused``,
``grant_steps``, ``reset_simulation``, ``steps_at_reset`` and
``state_hooks`` (called after each state publication, lock held).

- ``joint_commands`` (sensor_msgs/JointState, in): commands as
  topic_based_ros2_control's TopicBasedSystem sends them
  (flexbeam_sim/sim/joint_commands.py says how each field drives the hub).
  Each goes on as the velocity or torque command it amounts to, recorded
  as that Float64 on hub/cmd_velocity or hub/cmd_torque, so that a
  recording resimulates it exactly.
- ``<trajectory_controller>/follow_joint_trajectory``
  (control_msgs/action/FollowJointTrajectory), the name a
  joint_trajectory_controller of that name serves, so MoveIt's simple
  controller manager and ``ros2 action send_goal`` drive the hub: goals
  checked as JTC's validate_trajectory_msg (rejected otherwise), planned
  by sim/jtc.py, then held to the physical limits of every drive (aborted
  with INVALID_GOAL and the reason); feedback (desired, actual, error) at
  every state publication (publish_rate, the control rate); path and goal
  tolerances and goal_time as JTC resolves them; a new goal preempts the
  active one (aborted, INVALID_GOAL, "Current goal preempted by new
  incoming action."); a cancel ends it CANCELED and brings the hub to rest
  smoothly (as JTC's decelerate on cancel, within the acceleration step
  the scene allows); any other command that takes the hub, a reset or a
  validity fault aborts it.
- simulation_interfaces (services under the node's name, as Gazebo's under
  its own): ``~/get_simulator_features``, ``~/get_simulation_state``,
  ``~/set_simulation_state``, ``~/reset_simulation``,
  ``~/step_simulation`` and the ``~/simulate_steps`` action, the same
  pause, step and reset as ``~/pause``, ``~/step`` and ``~/reset``
  (which stay).  Where the standard leaves a choice, as ros_gz_sim's
  server does: stopped = paused and no step since the last reset
  (Gazebo: paused at iteration 0); setting STATE_STOPPED pauses and
  resets; a state already in force answers OK; only STOPPED, PAUSED and
  PLAYING can be set (FEATURE_UNSUPPORTED otherwise); a reset keeps the
  pause as it is; stepping needs the simulation paused (OPERATION_FAILED
  "Simulation has to be paused before stepping"), and a step request is
  answered once its steps are taken.  Unlike Gazebo, a reset leaves the
  simulation clock running on (it never runs backwards here: recordings,
  use_sim_time nodes), so SIMULATION_RESET_TIME is not in the features
  and SCOPE_TIME or SCOPE_SPAWNED alone is FEATURE_UNSUPPORTED; DEFAULT,
  ALL and STATE reset the arm.

The action and the services live on a second node, ``<name>_control``,
spun by a single-threaded executor of its own: the sim node's events
executor does not run rclpy's coroutines (an action's execution, a service
that answers later).  Where control_msgs or simulation_interfaces is not
installed, that part is left out and one line at start-up says so.
"""
from __future__ import annotations

import math
import threading
import time

from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from flexbeam_sim.nodes import messages
from flexbeam_sim.nodes.parameters import describe as _describe
from flexbeam_sim.nodes.spinning import spin_until
from flexbeam_sim.sim import joint_commands
from flexbeam_sim.sim import jtc
from flexbeam_sim.sim.engine import JTC
from flexbeam_sim.sim.engine import SAFE_FRACTION
from flexbeam_sim.sim.engine import TORQUE
from rclpy.action import ActionServer
from rclpy.action import CancelResponse
from rclpy.action import GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

# A trajectory's bytes are bounded before it is decoded: decoding builds a
# Python object per point, and a 10^6-point message stalled the node for
# seconds (docs/robustness.md).  The bound lets jtc.MAX_POINTS points of a
# few joints with all four fields through.
MAX_TRAJECTORY_BYTES = 4 * 1024 * 1024
# The steps one StepSimulation or SimulateSteps call may ask for (Gazebo's: uint32).
MAX_STEPS = 2 ** 32 - 1
POLL = 0.01         # s, how often pending step requests are looked at
JTC_TOPIC = 'follow_joint_trajectory'     # the recorded topic of an accepted goal

PARAMETERS = {
    'position_proportional_gain': (1.0, _describe(
        'joint_commands position: the hub turns at this gain times the position error times '
        "publish_rate (gz_ros2_control's rule; 1 = the setpoint is reached in one period).",
        floating=(0.0, 1.0))),
    'trajectory_controller': ('joint_trajectory_controller', _describe(
        'Name of the joint_trajectory_controller whose FollowJointTrajectory action the node '
        'serves (<name>/follow_joint_trajectory); empty = none (a ros2_control stack serves '
        'it). Read at start-up.')),
}
# allow_integration_in_goal_trajectories and allow_nonzero_velocity_at_trajectory_end,
# the engine's too, are settings of sim/settings.py (jtc.options_of reads them)


def decode_trajectory(data: bytes):
    """Return the JointTrajectory in `data`, or the reason it is not decoded (a str)."""
    if len(data) > MAX_TRAJECTORY_BYTES:
        return (f'trajectory message of {len(data)} bytes, more than the '
                f'{MAX_TRAJECTORY_BYTES} a command may take here (split it)')
    return deserialize_message(data, JointTrajectory)


def attach(sim):
    """Give the sim node its ros2_control, JTC and simulation_interfaces interfaces."""
    return ControlInterfaces(sim)


class ControlInterfaces:
    """See the module docstring."""

    def __init__(self, sim):
        self.sim = sim
        self._log = sim.get_logger()
        sim.create_subscription(JointState, 'joint_commands', self._on_joint_command, 1000)
        # a node-local name rule: it wins over a global `__node:=` given to the simulator
        name = f'{sim.get_name()}_control'
        self.node = Node(name, namespace=sim.get_namespace(), context=sim.context,
                         cli_args=['--ros-args', '-r', f'__node:={name}'])
        self.goal = None            # the FollowJointTrajectory goal that drives the hub
        self._group = ReentrantCallbackGroup()
        self._stop = threading.Event()
        # several threads: a step request waits in one while a cancel comes in another
        self.executor = MultiThreadedExecutor(num_threads=4, context=sim.context)
        self.executor.add_node(self.node)
        self._trajectory_action()
        self._simulation_interfaces()
        sim.state_hooks.append(self._on_state)
        self._thread = threading.Thread(target=spin_until, args=(self.executor, self._stop),
                                        daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=5.0)     # a step request still waiting ends above
        self.node.destroy_node()

    # -- ros2_control through topics ------------------------------------------------------
    def _on_joint_command(self, msg: JointState) -> None:
        sim = self.sim
        with sim.lock:
            try:
                kind, value = joint_commands.convert(
                    msg.name, msg.position, msg.velocity, msg.effort,
                    sim.engine.plant.hub_angle, sim.settings['position_proportional_gain'],
                    sim.settings['publish_rate'])
            except ValueError as err:       # CommandRefused
                sim.engine.refused += 1
                sim.engine.last_refusal = f'joint_commands: {err}'
                self._log.warning(f'refused joint_commands: {err}', throttle_duration_sec=1.0)
                sim._note_command('joint_commands', msg, False, str(err))
                return
        topic = 'hub/cmd_torque' if kind == TORQUE else 'hub/cmd_velocity'
        sim._command(topic, Float64(data=value), kind, value)

    # -- FollowJointTrajectory ----------------------------------------------------------
    def _trajectory_action(self) -> None:
        name = self.sim.settings['trajectory_controller']
        if not name:
            return
        try:
            from control_msgs.action import FollowJointTrajectory
        except ImportError:
            self._log.warning('FollowJointTrajectory not served: control_msgs is not installed')
            return
        self.action_type = FollowJointTrajectory
        self.action_name = f'{name}/follow_joint_trajectory'
        self.action = ActionServer(
            self.node, FollowJointTrajectory, self.action_name,
            execute_callback=self._execute, goal_callback=self._goal_received,
            handle_accepted_callback=self._goal_accepted, cancel_callback=self._cancel,
            callback_group=self._group)

    def _goal_received(self, goal) -> GoalResponse:
        sim = self.sim
        with sim.lock:
            engine = sim.engine
            if engine.fault is not None:
                self._log.error(f"can't accept new action goals: the model is stopped "
                                f'({engine.fault})')
                return GoalResponse.REJECT
            try:
                jtc.validate(goal.trajectory, engine.stamp_ns(), engine.jtc_options)
            except jtc.Refused as err:
                self._log.error(f'rejected goal on {self.action_name}: {err}')
                sim._note_command(JTC_TOPIC, goal.trajectory, False, str(err))
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _goal_accepted(self, handle) -> None:
        sim = self.sim
        result = self.action_type.Result
        done = Future()
        with sim.lock:
            self._end(result.INVALID_GOAL, 'Current goal preempted by new incoming action.')
            trajectory = handle.request.trajectory
            refusal = sim.command_locked(JTC_TOPIC, trajectory, JTC, trajectory,
                                         messages.nanoseconds(trajectory.header.stamp))
            if refusal:
                done.set_result(('abort', result.INVALID_GOAL, refusal))
            else:
                engine = sim.engine
                tolerances, why = jtc.goal_tolerances(
                    jtc.Tolerances(), _seconds(handle.request.goal_time_tolerance),
                    [(t.name, t.position) for t in handle.request.path_tolerance],
                    [(t.name, t.position) for t in handle.request.goal_tolerance])
                if why:
                    self._log.error(why)
                self.goal = _Goal(handle, done, engine.drive.profile, tolerances,
                                  engine.accepted, sim.steps_at_reset)
        handle.execute()

    async def _execute(self, handle):
        goal = self.goal if self.goal is not None and self.goal.handle is handle else None
        done = goal.done if goal is not None else None
        if done is None:        # refused or preempted before it ran
            outcome = ('abort', self.action_type.Result.INVALID_GOAL, 'goal ended before it ran')
        else:
            outcome = await done
        how, code, text = outcome
        result = self.action_type.Result(error_code=code, error_string=text)
        if how == 'succeed':
            handle.succeed()
        elif how == 'cancel':
            handle.canceled()
        else:
            handle.abort()
        return result

    def _cancel(self, handle) -> CancelResponse:
        sim = self.sim
        with sim.lock:
            goal = self.goal
            if goal is not None and goal.handle is handle:
                self.goal = None
                goal.done.set_result(('cancel', 0, ''))
                self._bring_to_rest()
        return CancelResponse.ACCEPT

    def _end(self, code: int, text: str) -> None:
        """Abort the active goal, if any (lock held)."""
        goal, self.goal = self.goal, None
        if goal is not None and not goal.done.done():
            goal.done.set_result(('abort', code, text))
            self._log.warning(f'{self.action_name}: {text}')

    def _bring_to_rest(self) -> None:
        """Stop the hub smoothly where it is (lock held), as JTC decelerates on cancel."""
        sim = self.sim
        engine = sim.engine
        rate = engine.plant.hub_rate
        bound = SAFE_FRACTION * engine.physics.step_acceleration
        seconds = max(0.05, 1.25 * abs(rate) / bound if math.isfinite(bound) else 0.0)
        stop = JointTrajectory(joint_names=list(jtc.JOINTS))
        ns = int(round(seconds * 1e9))
        stop.points.append(JointTrajectoryPoint(
            positions=[engine.plant.hub_angle + 0.5 * rate * seconds], velocities=[0.0],
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
        refusal = sim.command_locked(JTC_TOPIC, stop, JTC, stop)
        if refusal:
            self._log.error(f'could not bring the hub to rest after the goal: {refusal}')

    def _on_state(self) -> None:
        """At each state publication (lock held): the goal's feedback and outcome."""
        goal = self.goal
        if goal is not None:
            self._monitor(goal)

    def _monitor(self, goal) -> None:
        sim = self.sim
        engine = sim.engine
        result = self.action_type.Result
        if engine.fault is not None or engine.accepted != goal.accepted \
                or sim.steps_at_reset != goal.reset:
            why = (f'the model stopped ({engine.fault})' if engine.fault is not None
                   else 'the hub was reset' if sim.steps_at_reset != goal.reset
                   else 'another command took the hub')
            self._end(result.INVALID_GOAL, f'Aborted: {why}')
            return
        t = engine.time
        profile = goal.profile
        measured = engine.measurement()
        desired_p, desired_v = profile.angle(t), profile.rate(t)
        feedback = self.action_type.Feedback(joint_names=list(jtc.JOINTS))
        feedback.header.stamp = _stamp(engine.stamp_ns())
        feedback.desired = JointTrajectoryPoint(positions=[desired_p], velocities=[desired_v])
        feedback.actual = JointTrajectoryPoint(positions=[measured.hub_angle],
                                               velocities=[measured.hub_rate])
        feedback.error = JointTrajectoryPoint(positions=[desired_p - measured.hub_angle],
                                              velocities=[desired_v - measured.hub_rate])
        time_from_start = t - profile.start
        feedback.desired.time_from_start = feedback.actual.time_from_start = \
            _duration(time_from_start)
        goal.handle.publish_feedback(feedback)
        judged = jtc.outcome(profile, goal.tolerances, t, measured.hub_angle, goal.first)
        goal.first = False
        if judged is None:
            return
        how, text = judged
        self.goal = None
        if how == jtc.SUCCEEDED:
            goal.done.set_result(('succeed', result.SUCCESSFUL, text))
            return
        code = result.PATH_TOLERANCE_VIOLATED if how == jtc.PATH_VIOLATED \
            else result.GOAL_TOLERANCE_VIOLATED
        goal.done.set_result(('abort', code, text))
        self._log.warning(f'{self.action_name}: {text}')
        self._bring_to_rest()

    # -- simulation_interfaces ----------------------------------------------------------
    def _simulation_interfaces(self) -> None:
        try:
            from simulation_interfaces import action as sim_action
            from simulation_interfaces import msg as sim_msg
            from simulation_interfaces import srv as sim_srv
        except ImportError:
            self._log.warning('simulation_interfaces not served: the package is not installed')
            return
        self.si_msg, self.si_srv, self.si_action = sim_msg, sim_srv, sim_action
        base = self.sim.get_fully_qualified_name()
        for srv, name, callback in (
                (sim_srv.GetSimulatorFeatures, 'get_simulator_features', self._features),
                (sim_srv.GetSimulationState, 'get_simulation_state', self._get_state),
                (sim_srv.SetSimulationState, 'set_simulation_state', self._set_state),
                (sim_srv.ResetSimulation, 'reset_simulation', self._reset),
                (sim_srv.StepSimulation, 'step_simulation', self._step)):
            self.node.create_service(srv, f'{base}/{name}', callback,
                                     callback_group=self._group)
        self.simulate_steps = ActionServer(
            self.node, sim_action.SimulateSteps, f'{base}/simulate_steps',
            execute_callback=self._simulate_steps, cancel_callback=self._cancel_steps,
            callback_group=self._group)

    def _result(self, code: int, text: str = ''):
        return self.si_msg.Result(result=code, error_message=text)

    def _features(self, request, response):
        f = self.si_msg.SimulatorFeatures
        response.features.features = [
            f.SIMULATION_RESET, f.SIMULATION_RESET_STATE, f.SIMULATION_STATE_GETTING,
            f.SIMULATION_STATE_SETTING, f.SIMULATION_STATE_PAUSE, f.STEP_SIMULATION_SINGLE,
            f.STEP_SIMULATION_MULTIPLE, f.STEP_SIMULATION_ACTION]
        response.features.custom_info = (
            'flexbeam_sim: one flexible arm, no entities or spawning; a reset keeps the '
            'simulation clock running on; a step is one model step (time_step)')
        return response

    def state(self) -> int:
        """Return the SimulationState the simulator is in (Gazebo's rule for stopped)."""
        s = self.si_msg.SimulationState
        sim = self.sim
        if not sim.paused:
            return s.STATE_PLAYING
        return s.STATE_STOPPED if sim.engine.steps == sim.steps_at_reset else s.STATE_PAUSED

    def _get_state(self, request, response):
        with self.sim.lock:
            response.state.state = self.state()
        response.result = self._result(self.si_msg.Result.RESULT_OK)
        return response

    def _set_state(self, request, response):
        s, r = self.si_msg.SimulationState, self.si_msg.Result
        wanted = request.state.state
        if wanted == s.STATE_STOPPED:
            self.sim.set_paused(True)
            self.sim.reset_simulation()
        elif wanted in (s.STATE_PAUSED, s.STATE_PLAYING):
            self.sim.set_paused(wanted == s.STATE_PAUSED)
        else:
            response.result = self._result(r.RESULT_FEATURE_UNSUPPORTED, (
                'Only the states [STATE_STOPPED, STATE_PAUSED, STATE_PLAYING] are supported'))
            return response
        response.result = self._result(r.RESULT_OK)
        return response

    def _reset(self, request, response):
        q, r = self.si_srv.ResetSimulation.Request, self.si_msg.Result
        if request.scope not in (q.SCOPE_DEFAULT, q.SCOPE_ALL, q.SCOPE_STATE):
            response.result = self._result(r.RESULT_FEATURE_UNSUPPORTED, (
                'Only reset scopes SCOPE_DEFAULT, SCOPE_ALL and SCOPE_STATE are supported '
                '(the simulation clock runs on; nothing is spawned)'))
            return response
        self.sim.reset_simulation()
        response.result = self._result(r.RESULT_OK)
        return response

    def _grant(self, steps: int):
        """Grant `steps` while paused; (start, target) in engine steps, or the refusal text."""
        sim = self.sim
        with sim.lock:
            if not sim.paused:
                return 'Simulation has to be paused before stepping'
            if steps > MAX_STEPS:
                return f'The requested number of steps exceeds the maximum supported ({MAX_STEPS})'
            start = sim.engine.steps
            return start, start + sim.grant_steps(steps)

    def _taken(self, target: int) -> str | None:
        """None while steps up to `target` are due; then '' or why they were not all taken."""
        if self._stop.is_set():
            return 'the simulator is shutting down'
        sim = self.sim
        with sim.lock:
            engine = sim.engine
            if engine.fault is not None:
                return f'stopped by a validity fault: {engine.fault}'
            if not sim.paused:
                return 'the simulation was resumed before the steps were taken'
            return '' if engine.steps >= target else None

    def _step(self, request, response):
        # blocks this thread of the control node's executor, not the sim node's
        r = self.si_msg.Result
        granted = self._grant(int(request.steps))
        if isinstance(granted, str):
            response.result = self._result(r.RESULT_OPERATION_FAILED, granted)
            return response
        while (text := self._taken(granted[1])) is None:
            time.sleep(POLL)
        response.result = self._result(r.RESULT_OPERATION_FAILED if text else r.RESULT_OK,
                                       text)
        return response

    def _simulate_steps(self, handle):
        action, r = self.si_action.SimulateSteps, self.si_msg.Result
        steps = int(handle.request.steps)
        granted = self._grant(steps)
        if isinstance(granted, str):
            handle.abort()
            return action.Result(result=self._result(r.RESULT_OPERATION_FAILED, granted))
        start, target = granted
        feedback = action.Feedback()
        while (text := self._taken(target)) is None:
            if handle.is_cancel_requested:
                with self.sim.lock:
                    left = target - self.sim.engine.steps
                    self.sim.grant_steps(-min(left, self.sim.grant_steps(0)))
                handle.canceled()
                return action.Result(result=self._result(r.RESULT_OK))
            completed = self.sim.engine.steps - start
            feedback.completed_steps, feedback.remaining_steps = completed, steps - completed
            handle.publish_feedback(feedback)
            time.sleep(POLL)
        if text:
            handle.abort()
            return action.Result(result=self._result(r.RESULT_OPERATION_FAILED, text))
        feedback.completed_steps, feedback.remaining_steps = steps, 0
        handle.publish_feedback(feedback)
        handle.succeed()
        return action.Result(result=self._result(r.RESULT_OK))

    def _cancel_steps(self, handle) -> CancelResponse:
        return CancelResponse.ACCEPT


class _Goal:
    """The active FollowJointTrajectory goal."""

    def __init__(self, handle, done, profile, tolerances, accepted, reset):
        self.handle, self.done, self.profile = handle, done, profile
        self.tolerances, self.accepted, self.reset = tolerances, accepted, reset
        self.first = True


def _seconds(d) -> float:
    return d.sec + d.nanosec * 1e-9


def _duration(seconds: float) -> Duration:
    ns = int(round(max(seconds, 0.0) * 1e9))
    return Duration(sec=ns // 10**9, nanosec=ns % 10**9)


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)
