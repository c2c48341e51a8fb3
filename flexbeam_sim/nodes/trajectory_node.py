"""
The `trajectory` node: plans a hub maneuver, prints the plan, sends it, exits.

    ros2 run flexbeam_sim trajectory                     # the thesis maneuver
    ros2 run flexbeam_sim trajectory --ros-args -p grid_points:=20 -p shape:=zvd

The plan comes from flexbeam_sim.planning.planner.  With grid_points 0 (the default)
the node first asks the simulator (parameter `simulator`, its node name) for
its scene, grid, time step and method over its parameter services and plans
for that model, so the mode is cancelled where it is simulated; if the
simulator does not answer, or with simulator '', it plans for the exact beam
of its own `scene` (resolved as the simulator resolves it).  Before
sending, the node prints te, the rate, the expected hub torque and the
vibration each of the first modes is predicted to keep (with
compare_shapes, also how every shape copes with frequency errors); a plan
the model cannot honour is refused with the reason and exit status 2.

Transports (relative names):

- ``trajectory``: one trajectory_msgs/JointTrajectory on ``hub/trajectory``,
  joint ``hub``, positions with velocities as joint_trajectory_controller
  takes them without allow_integration_in_goal_trajectories: a pair of
  points 1 ns apart at each rate edge, at the rates before and after it,
  on the held-rate angle from the hub's angle (read from ``joint_states``
  before sending), so JTC's cubics between them are the held rates and the
  ramp across each pair is the rate step (planning/edges.py).  The last
  point is at rest.  header.stamp is zero (start at the simulator's next
  step) or, with start_delay > 0, now + start_delay on this node's clock
  (use_sim_time to share the simulator's).
- ``stream``: std_msgs/Float64 on ``hub/cmd_velocity`` at stream_rate Hz,
  each value the mean rate over the coming period (so the angle comes out
  right); edges are quantised to the stream period and delivery jitter, so
  cancellation is only approximate.  Then 0, and exit.

The node waits (up to wait_timeout s, 0 = forever) until the simulator
subscribes to the chosen topic, so nothing is sent into the void.
"""
from __future__ import annotations

import math
import sys
import time

from builtin_interfaces.msg import Duration
from flexbeam_sim.model.methods import DEFAULT_METHOD
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes import arguments
from flexbeam_sim.nodes.entry import INTERRUPTED
from flexbeam_sim.nodes.parameters import describe
from flexbeam_sim.planning import planner
from flexbeam_sim.planning import sensitivity
from flexbeam_sim.planning.edges import held_rate_points
from flexbeam_sim.sim.engine import HUB_JOINT
from rcl_interfaces.msg import Parameter as ParameterMsg
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.duration import Duration as Span
from rclpy.exceptions import InvalidServiceNameException
from rclpy.exceptions import InvalidTopicNameException
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.time import Time
from rclpy.validate_full_topic_name import validate_full_topic_name
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

EXIT_OK, EXIT_FAILED, EXIT_REFUSED = 0, 1, 2
TRANSPORTS = ('trajectory', 'stream')
MAX_START_DELAY = 86400.0   # s; a stamp must stay far inside builtin_interfaces/Time's int32 s
# While streaming, the simulator is taken for dead when nobody has subscribed
# for LOST_SUBSCRIBER_GRACE (wall s: a simulator that shut down), when it has
# acknowledged none of the commands for UNACKNOWLEDGED_GRACE (a killed or
# frozen process: DDS forgets its subscription only when its lease runs out,
# 20 s later; a live one's middleware acknowledges however busy the node, but
# on a loaded machine not always within 2 s: the grace spans Fast DDS's
# default 3 s heartbeat period), or, with use_sim_time, when /clock stood
# still for wait_timeout wall seconds.
LOST_SUBSCRIBER_GRACE = 1.0
UNACKNOWLEDGED_GRACE = 5.0


def _read_only(text, **ranges):
    # the plan is made once, at start-up: nothing to change at run time
    return describe(text, read_only=True, **ranges)


PARAMETERS = {
    'scene': (DEFAULT_SCENE, _read_only(
        'Scene YAML the simulator runs (a path, or a file name in the package config/).')),
    'angle': (math.pi / 2, _read_only('Turn of the hub, rad (at least 1e-9).')),
    'final_time': (0.0, _read_only('Pulse length te, s; 0 = from rate, or from mode and k.')),
    'rate': (0.0, _read_only('Pulse rate, rad/s; 0 = angle / te.')),
    'mode': (1, _read_only(
        'Mode the maneuver leaves at rest (k-cancelling te, smoothed edges, shaper).',
        integer=(1, 1000))),
    'k': (6, _read_only(
        'Vibration periods of the mode during the pulse, for the cancelling te.',
        integer=(1, 100000))),
    'shape': ('rectangular', _read_only(
        'Pulse shape.', constraints='one of: ' + ', '.join(planner.SHAPES))),
    'robust': (False, _read_only(
        'Ignore shape and k: plan the shortest shape (and k) whose residual '
        'stays under `threshold` for frequency errors across `band`.')),
    'band': (0.05, _read_only(
        'Half-width of the frequency-error band for robust, as a fraction '
        '(0.05 = the frequency within +-5 %).', floating=(0.0, 0.5))),
    'threshold': (0.05, _read_only(
        'Largest residual for robust, as a fraction of the unshaped '
        "pulse's residual.", floating=(0.001, 1.0))),
    'ramp': (0.0, _read_only(
        'Edge length of the smoothed pulse, s; 0 = 1.5 periods of the mode.')),
    'sample_period': (1e-3, _read_only(
        'Step length of the smoothed pulse across its edges, s.', floating=(1e-5, 1.0))),
    'transport': ('trajectory', _read_only(
        'How to send.', constraints='one of: ' + ', '.join(TRANSPORTS))),
    'stream_rate': (100.0, _read_only(
        'Rate of hub/cmd_velocity messages when streaming, Hz.', floating=(0.1, 10000.0))),
    'repeat': (1, _read_only('Number of copies of the maneuver.', integer=(1, 1000))),
    'back_and_forth': (False, _read_only('Reverse every other copy.')),
    'dwell': (0.0, _read_only('Rest between copies, s.')),
    'start_delay': (0.0, _read_only(
        "Start this long after sending, s on this node's clock; "
        "0 = at the simulator's next step.",
        floating=(0.0, MAX_START_DELAY))),
    'grid_points': (0, _read_only(
        'Plan for a grid of N cells (its frequencies); 0 = ask the '
        'simulator for its model, else the exact beam.', integer=(0, 2000))),
    'simulator': ('sim', _read_only(
        'Name of the simulator node whose scene, grid, step and method '
        'the plan is made for (asked over its parameter services) when '
        "grid_points is 0; '' = plan for the exact beam.")),
    'method': (DEFAULT_METHOD, _read_only(
        "The simulator's beam model, with grid_points.",
        constraints='one of: ' + ', '.join(METHODS))),
    'time_step': (0.0, _read_only(
        "The simulator's time step, s, with grid_points; 0 = ignore the "
        "time scheme's frequency shift.")),
    'wait_timeout': (10.0, _read_only(
        'Wall seconds to wait for the simulator to subscribe; 0 = forever.')),
    'dry_run': (False, _read_only('Print the plan a real run would send (asking the simulator '
                                  'as a real run does) and exit without sending.')),
    'compare_shapes': (False, _read_only(
        'Print under the plan how every shape of the same pulse length copes with frequency '
        'errors (each shape planned again before anything is sent; docs/sensitivity.md).')),
    'wait_until_done': (False, _read_only(
        'After sending, wait until the maneuver has run on the simulation clock (the stamps '
        'of joint_states), then exit; the launch file ends the run this way.')),
}


class TrajectoryNode(Node):
    """Plans on construction (`plan`, or `refusal` with the reason); `run()` sends."""

    def __init__(self, **kwargs):
        super().__init__('trajectory', **kwargs)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)   # runs when /clock does not
        self.plan: planner.Plan | None = None
        self.refusal: str | None = None
        try:
            for name, (default, descriptor) in PARAMETERS.items():
                self.declare_parameter(name, default, descriptor)
        except ParameterException as err:
            # e.g. angle:=1 (an integer) for a double: say which, instead of a traceback
            self.refusal = f'{err} (write floating-point values with a decimal point)'
            self.settings = {}
            return
        self.settings = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.refusal = self._simulator_name_problem(self.settings['simulator'])
        if self.refusal is not None:
            return
        try:
            self.plan = make_plan(self.settings)
        except (planner.PlanError, ParameterError) as err:
            self.refusal = str(err)
        self._latest_stamp_ns = None    # of the simulator's joint_states
        self._hub_angle = None          # rad, the hub's in the latest joint_states
        transport = self.settings['transport']
        if self.settings['wait_until_done'] or transport == 'trajectory':
            # depth 1: a message waiting in the queue is the latest one, never a stale backlog
            self.create_subscription(JointState, 'joint_states', self._on_joint_state, 1)
        if transport == 'stream':
            self._publisher = self.create_publisher(Float64, 'hub/cmd_velocity', 10)
        else:
            self._publisher = self.create_publisher(JointTrajectory, 'hub/trajectory', 10)

    def _simulator_name_problem(self, name) -> str | None:
        """Why `name` cannot name a node whose parameter services we can call, or None."""
        if not name:
            return None
        service = f'{name}/get_parameters'
        try:
            full = expand_topic_name(service, self.get_name(), self.get_namespace())
            validate_full_topic_name(full, is_service=True)
        except (InvalidServiceNameException, InvalidTopicNameException, ValueError):
            return (f"simulator {name!r} is not a valid node name (a name such as 'sim' or "
                    "'/robot/sim'; '' plans for the exact beam)")
        return None

    # -- running --------------------------------------------------------------------------
    def run(self, spin: bool = True, out=print) -> int:
        """
        Print the plan, wait for the simulator, send. Returns the exit status.

        spin=False when an executor elsewhere already spins this node.
        """
        log = self.get_logger()
        if self.refusal is not None:
            log.error(f'refused: {self.refusal}')
            return EXIT_REFUSED
        self._spinner = None
        if spin:
            self._spinner = SingleThreadedExecutor(context=self.context)
            self._spinner.add_node(self)
        try:
            if self.settings['simulator'] and not self.settings['grid_points']:
                status = self._plan_for_simulator()
                if status is not None:
                    return status
            out(describe_plan(self.plan, self.settings))
            if self.settings['dry_run']:
                return EXIT_OK
            return self._send()
        finally:
            if self._spinner is not None:
                self._spinner.remove_node(self)
                self._spinner.shutdown()

    def _plan_for_simulator(self) -> int | None:
        """
        Re-plan for the model the simulator runs; None to go on, else the exit status.

        The model is the simulator's scene, grid, step and method, so that the
        mode is cancelled where it is simulated.
        """
        log = self.get_logger()
        names = ['scene', 'grid_points', 'time_step', 'method']
        client = AsyncParameterClient(self, self.settings['simulator'])
        wait = self.settings['wait_timeout']
        simulator = self.settings['simulator']
        # without the simulator there is nothing to plan for: a plan for the exact
        # beam would not cancel the mode where it is simulated
        hint = ('is it running, in this namespace and ROS domain? To plan for the exact beam '
                "without a simulator, pass simulator:=''")
        if not self._wait(client.services_are_ready, wait):
            log.error(f"simulator '{simulator}' did not answer within {wait:g} s ({hint})")
            return EXIT_FAILED
        future = client.get_parameters(names)
        if not self._wait(future.done, wait) or future.result() is None:
            log.error(f"simulator '{simulator}' did not send its parameters within {wait:g} s "
                      f'({hint})')
            return EXIT_FAILED
        values = {name: value_of(v) for name, v in zip(names, future.result().values)}
        settings = {**self.settings, **values}
        try:
            self.plan = make_plan(settings)
        except (planner.PlanError, ParameterError) as err:
            log.error(f"refused for the simulator's model: {err}")
            return EXIT_REFUSED
        return None

    def _send(self) -> int:
        log = self.get_logger()
        topic = self._publisher.topic_name
        if not self._wait(lambda: self._publisher.get_subscription_count() > 0,
                          self.settings['wait_timeout']):
            log.error(f'nobody subscribes to {topic} after {self.settings["wait_timeout"]:g} s: '
                      f'is the simulator running in this namespace and ROS domain?')
            return EXIT_FAILED
        if self.settings['transport'] == 'stream':
            return self._stream()
        if self.settings['start_delay'] > 0.0 and self._now_when_clock_runs() is None:
            log.error(f"no /clock within {self.settings['wait_timeout']:g} s (use_sim_time): "
                      'cannot stamp the start; is the simulator running? nothing sent')
            return EXIT_FAILED
        # the positions start at the hub's angle, which only the simulator knows
        if not self._wait(lambda: self._hub_angle is not None, self.settings['wait_timeout']):
            log.error(f"no {self.resolve_topic_name('joint_states')} with joint '{HUB_JOINT}' "
                      f"within {self.settings['wait_timeout']:g} s: the trajectory's positions "
                      "start at the hub's angle; nothing sent")
            return EXIT_FAILED
        msg = self.trajectory_message(self._hub_angle)
        self._publisher.publish(msg)
        # the node exits right after: make sure the message got there first
        if not self._publisher.wait_for_all_acked(Span(seconds=5.0)):
            log.error('the simulator did not acknowledge the trajectory within 5 s: '
                      'it may not have arrived')
            return EXIT_FAILED
        log.info(f'sent {len(msg.points)} trajectory points on {topic}')
        if self.settings['wait_until_done']:
            return self._wait_until_done(msg)
        return EXIT_OK

    def _on_joint_state(self, msg: JointState) -> None:
        self._latest_stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if HUB_JOINT in msg.name and len(msg.position) == len(msg.name):
            self._hub_angle = float(msg.position[list(msg.name).index(HUB_JOINT)])

    def _wait_until_done(self, msg: JointTrajectory) -> int:
        """Wait until the simulator's stamps pass the maneuver's end; 1 if it stops first."""
        log = self.get_logger()
        states = self.resolve_topic_name('joint_states')

        def gone():
            return self.count_publishers(states) == 0
        self._latest_stamp_ns = None     # the first stamp from now on is the trajectory's start
        if not self._wait(lambda: self._latest_stamp_ns is not None or gone(), 0.0) or gone():
            log.error(f'no {states} from the simulator: cannot tell when the maneuver ends')
            return EXIT_FAILED
        # the simulator starts a zero-stamped trajectory at its next step after receipt
        requested = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        start = max(self._latest_stamp_ns, requested)
        last = msg.points[-1].time_from_start
        end = start + last.sec * 1_000_000_000 + last.nanosec
        if not self._wait(lambda: self._latest_stamp_ns > end or gone(), 0.0) or gone():
            log.error('the simulator stopped before the maneuver ended')
            return EXIT_FAILED
        log.info(f'the maneuver ran to its end at {end * 1e-9:.3f} s of simulation time')
        return EXIT_OK

    def trajectory_message(self, hub_angle: float) -> JointTrajectory:
        """Return the plan as points with positions and velocities from the hub at hub_angle."""
        steps = self.plan.profile
        msg = JointTrajectory(joint_names=[HUB_JOINT])
        delay = self.settings['start_delay']
        if delay > 0.0:
            msg.header.stamp = (self._now_when_clock_runs() + Span(seconds=delay)).to_msg()
        for ns, position, velocity in held_rate_points(steps.times, steps.rates, hub_angle):
            msg.points.append(JointTrajectoryPoint(
                positions=[position], velocities=[velocity],
                time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
        return msg

    def _stream(self) -> int:
        steps = self.plan.profile
        period = 1.0 / self.settings['stream_rate']
        log = self.get_logger()
        now = self._now_when_clock_runs()
        if now is None:
            log.error(f"no /clock within {self.settings['wait_timeout']:g} s (use_sim_time): "
                      'is the simulator running? nothing sent')
            return EXIT_FAILED
        start = now + Span(seconds=self.settings['start_delay'])
        state = {'done': False, 'dead': None}
        watch = _Liveness(self._publisher, self.get_clock(), self.settings['wait_timeout'])

        def check():
            state['dead'] = state['dead'] or watch.problem()

        def tick():
            if state['dead'] is not None:
                return
            elapsed = (self.get_clock().now() - start).nanoseconds * 1e-9
            if elapsed < 0.0:
                return
            if elapsed >= steps.times[-1]:
                self._publisher.publish(Float64(data=0.0))
                state['done'] = True
                return
            rate = (steps.angle(elapsed + period) - steps.angle(elapsed)) / period
            self._publisher.publish(Float64(data=float(rate)))

        timer = self.create_timer(period, tick)
        watchdog = self.create_timer(0.1, check, clock=self._steady)
        self._wait(lambda: state['done'] or state['dead'] is not None, 0.0)
        self.destroy_timer(timer)
        self.destroy_timer(watchdog)
        if state['dead'] is not None:
            log.error(f"streaming stopped: {state['dead']}; the maneuver is incomplete")
            return EXIT_FAILED
        if not self._publisher.wait_for_all_acked(Span(seconds=5.0)):
            log.error('the simulator did not acknowledge the last commands within 5 s')
            return EXIT_FAILED
        log.info('streamed the maneuver on hub/cmd_velocity')
        return EXIT_OK

    def _now_when_clock_runs(self) -> Time | None:
        """
        Return now on this node's clock; None if /clock does not run (use_sim_time).

        With use_sim_time, now is the time of a /clock taken from here on,
        within wait_timeout: the node takes /clock only while it spins, so the
        last one it took may be as old as the planning (a stream started from
        that had run its course at the first tick and sent only its final 0).
        """
        clock = self.get_clock()
        if not clock.ros_time_is_active:
            return clock.now()
        taken = clock.now().nanoseconds
        if not self._wait(lambda: clock.now().nanoseconds not in (0, taken),
                          self.settings['wait_timeout']):
            return None
        return clock.now()

    def _wait(self, predicate, timeout) -> bool:
        end = time.monotonic() + timeout if timeout > 0 else math.inf
        while not predicate():
            if time.monotonic() > end or not rclpy.ok(context=self.context):
                return False
            if self._spinner is not None:
                self._spinner.spin_once(timeout_sec=0.01)
            else:
                time.sleep(0.01)
        return True


class _Liveness:
    """Tell a simulator that stopped listening, or whose /clock stopped, while streaming."""

    def __init__(self, publisher, clock, clock_timeout):
        self._publisher, self._clock = publisher, clock
        self._clock_timeout = clock_timeout if clock.ros_time_is_active else 0.0
        now = time.monotonic()
        self._heard, self._ticked, self._last_stamp = now, now, clock.now().nanoseconds
        self._acknowledged = now

    def problem(self) -> str | None:
        now = time.monotonic()
        if self._publisher.get_subscription_count() > 0:
            self._heard = now
        elif now - self._heard > LOST_SUBSCRIBER_GRACE:
            return (f'nobody subscribes to {self._publisher.topic_name} any more '
                    f'(for {now - self._heard:.1f} s): the simulator is gone')
        if self._publisher.wait_for_all_acked(Span(seconds=0)):    # does not wait
            self._acknowledged = now
        elif now - self._acknowledged > UNACKNOWLEDGED_GRACE:
            return (f'the simulator has acknowledged none of the commands on '
                    f'{self._publisher.topic_name} for {now - self._acknowledged:.1f} s: its '
                    'process is gone (killed?) or frozen')
        if self._clock_timeout > 0.0:
            stamp = self._clock.now().nanoseconds
            if stamp != self._last_stamp:
                self._last_stamp, self._ticked = stamp, now
            elif now - self._ticked > self._clock_timeout:
                return (f'/clock has not moved for {now - self._ticked:.1f} s (use_sim_time): '
                        'the simulator stopped or paused')
        return None


def value_of(parameter_value):
    """Return the Python value of an rcl_interfaces ParameterValue."""
    return Parameter.from_parameter_msg(ParameterMsg(name='_', value=parameter_value)).value


def make_plan(settings) -> planner.Plan:
    """Make the plan the node's parameters ask for (raises PlanError with the reason)."""
    if settings['transport'] not in TRANSPORTS:
        raise planner.PlanError(
            f"unknown transport {settings['transport']!r}; choose from {TRANSPORTS}")
    for name in ('start_delay', 'wait_timeout'):
        if not (math.isfinite(settings[name]) and settings[name] >= 0.0):
            raise planner.PlanError(
                f'{name} must be 0 or a positive number of seconds, got {settings[name]}')
    scene = load_scene(settings['scene'])
    # the frequencies of the model the scene simulates (damping does not move them
    # enough to matter)
    effects = scene.undamped().compiled_effects()
    time_step = settings['time_step'] if settings['grid_points'] else 0.0
    model = planner.PlanningModel(scene.beam, settings['grid_points'], settings['method'],
                                  time_step, effects)
    if settings['robust']:
        plan = sensitivity.robust_plan(
            model, settings['angle'], settings['band'], settings['threshold'],
            final_time=settings['final_time'], rate=settings['rate'], mode=settings['mode'],
            ramp=settings['ramp'], sample_period=settings['sample_period'])
    else:
        plan = planner.plan_maneuver(
            model, settings['angle'], final_time=settings['final_time'], rate=settings['rate'],
            mode=settings['mode'], k=settings['k'], shape=settings['shape'], ramp=settings['ramp'],
            sample_period=settings['sample_period'])
    return planner.sequence(plan, settings['repeat'], settings['back_and_forth'],
                            settings['dwell'])


def describe_plan(plan: planner.Plan, settings) -> str:
    """Describe the plan; with compare_shapes, how every shape of its pulse length copes."""
    if not settings['compare_shapes']:
        return plan.describe()
    rows = sensitivity.compare_shapes(
        plan.model, settings['angle'], final_time=plan.final_time, mode=settings['mode'],
        ramp=settings['ramp'], sample_period=settings['sample_period'])
    return plan.describe() + '\n' + sensitivity.describe_comparison(rows, settings['mode'])


def main(args=None) -> int:
    args = list(sys.argv if args is None else args)
    arguments.parse(arguments.parser('trajectory', __doc__.strip().split('\n')[0]), args)
    rclpy.init(args=args)
    status = EXIT_FAILED
    node = None
    try:
        node = TrajectoryNode()
        status = node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        status = INTERRUPTED        # Ctrl-C: not a failure of the maneuver (nodes/entry.py)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
