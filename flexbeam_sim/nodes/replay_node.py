"""`replay FILE`: republish an MCAP recording, or resimulate it.

    ros2 run flexbeam_sim replay run.mcap [--rate 2] [--start 1.5] [--topics /tip/deflection ...]
                                          [--loop] [--clock] [--delay 0.5]
                                          [--wait-subscribers 10]
    ros2 run flexbeam_sim replay run.mcap --resimulate [--tolerance 1e-12]

Replay publishes every recorded topic (or the ``--topics`` chosen) with its
recorded type, on its recorded name, on the recorded schedule (log times)
scaled by ``--rate`` (0 = as fast as possible), starting ``--start`` seconds
into the recording; ``--loop`` starts over at the end; ``--clock`` publishes
``/clock`` from the recording's log times (the recorded ``/clock`` topic is
then left out).  A file cut off by a hard kill is replayed up to its last
complete chunk, and replay says how much it recovered.

``--resimulate`` needs no ROS graph: it rebuilds the model from the recorded
parameters (scene, grid_points, time_step, method, limits, timeout), feeds
the recorded accepted commands through the same engine the ``sim`` node runs
(``engine.Engine``) at the simulation times they took effect, applies the
recorded parameter changes, and compares tip deflection, hub torque and the
joint state with the recorded outputs at every recorded output time.  It
prints the largest difference per quantity; with identical parameters they
are 0.  Exit status 3 if a difference exceeds ``--tolerance`` (if given).
Resets through ``~/reset`` are not recorded, so a run that was reset does not
resimulate past the reset.

Errors (not MCAP, corrupt, a topic that is not in the file, not a ``sim``
recording for ``--resimulate``): a message on stderr and exit status 1.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from dataclasses import field
import json
import math
import sys
import time

from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import message_class
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.nodes.recording import PARAMETERS_RECORD
from flexbeam_sim.nodes.recording import TOPICS_RECORD
from flexbeam_sim.sim.engine import check_torque
from flexbeam_sim.sim.engine import check_velocity
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import trajectory_profile

EXIT_ERROR = 1
EXIT_DIFFERENT = 3


def parse_args(argv):
    p = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n\n')[0])
    p.add_argument('file', help='MCAP recording')
    p.add_argument('--rate', type=float, default=1.0,
                   help='playback speed factor (default 1; 0 = as fast as possible)')
    p.add_argument('--start', type=float, default=0.0,
                   help='start this many seconds into the recording (default 0)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    p.add_argument('--loop', action='store_true', help='start over at the end')
    p.add_argument('--clock', action='store_true',
                   help='publish /clock from the recording (recorded /clock is left out)')
    p.add_argument('--delay', type=float, default=0.5,
                   help='wall seconds to wait for discovery before the first message (default 0.5)')
    p.add_argument('--wait-subscribers', type=float, default=0.0, metavar='SECONDS',
                   help='first wait up to this long until every replayed topic has a subscriber')
    p.add_argument('--resimulate', action='store_true',
                   help='rerun the model on the recorded commands and compare, without DDS')
    p.add_argument('--tolerance', type=float, default=None,
                   help='with --resimulate: exit 3 if a difference exceeds this')
    a = p.parse_args(argv)
    if a.rate < 0 or not math.isfinite(a.rate):
        p.error('--rate must be >= 0')
    if a.start < 0:
        p.error('--start must be >= 0')
    return a


def _topic_names(bag, wanted):
    """Recorded names for the requested ones; 'tip/deflection' finds '/ns/tip/deflection' if unique."""
    if wanted is None:
        return None
    present = list(bag.contents.topics)
    names = []
    for name in wanted:
        if name in present:
            names.append(name)
            continue
        matches = [t for t in present if t.endswith('/' + name.lstrip('/'))]
        if len(matches) == 1:
            names.append(matches[0])
        else:
            names.append(name)   # bag.messages raises, naming the topics present
    return names


# -- resimulation ------------------------------------------------------------------------

@dataclass
class Comparison:
    steps: int = 0
    outputs: int = 0          # recorded output messages compared
    commands: int = 0         # recorded commands fed to the model
    parameter_changes: int = 0
    max_diff: dict = field(default_factory=lambda: {
        'tip deflection (m)': 0.0, 'hub torque (N m)': 0.0, 'joint position (rad)': 0.0,
        'joint velocity (rad/s)': 0.0, 'joint effort (N m)': 0.0})
    problems: list = field(default_factory=list)

    def report(self) -> str:
        lines = [f'resimulated {self.steps} steps, {self.commands} commands, '
                 f'{self.parameter_changes} parameter changes; compared {self.outputs} outputs']
        width = max(len(k) for k in self.max_diff)
        lines += [f'  max |difference| {k:<{width}}  {v:.3g}' for k, v in self.max_diff.items()]
        lines += [f'  problem: {p}' for p in self.problems]
        return '\n'.join(lines)

    @property
    def largest(self) -> float:
        return max(self.max_diff.values())


def _parameter_records(bag):
    records = []
    for name, data in bag.contents.metadata:
        if name == PARAMETERS_RECORD:
            values = {k: json.loads(v) for k, v in data.items() if not k.startswith('_')}
            records.append((int(data['_time_ns']), int(data['_accepted_before']), values,
                            data.get('_scene_path', ''), int(data['_origin_ns'])))
    if not records:
        raise BagError(f'{bag.path} has no parameters record: not recorded by the sim node '
                       f'(cannot resimulate)')
    return records


def _build_plant(values, scene_path):
    from pathlib import Path

    from flexbeam_sim.model.scene import load_scene
    if scene_path and Path(scene_path).exists():
        scene = load_scene(scene_path)
    else:
        scene = load_scene(values['scene'])
    return Plant(scene, values['grid_points'], values['time_step'], values['method'])


def resimulate(bag) -> Comparison:
    records = _parameter_records(bag)
    _, _, params, scene_path, origin = records[0]
    changes = records[1:]
    topics = dict(next((d for n, d in bag.contents.metadata if n == TOPICS_RECORD), {}))
    if not topics:
        raise BagError(f'{bag.path} has no topics record: not recorded by the sim node')
    command_of = {topics[k]: k for k in ('hub/cmd_velocity', 'hub/cmd_torque', 'hub/trajectory', 'reset')
                  if k in topics}
    output_of = {topics[k]: k for k in ('tip/deflection', 'hub/torque', 'joint_states')}
    present = [t for t in list(command_of) + list(output_of) if t in bag.contents.topics]

    engine = Engine(_build_plant(params, scene_path))
    state = {'params': params, 'limits': Limits(params['max_velocity'], params['max_torque']),
             'accepted': 0}
    result = Comparison()

    def now_ns():
        return origin + int(round(engine.time * 1e9))

    def apply_due_changes():
        while changes and changes[0][0] <= now_ns() and changes[0][1] <= state['accepted']:
            _, _, values, path, _ = changes.pop(0)
            old = state['params']
            if any(values[k] != old[k] for k in ('scene', 'grid_points', 'time_step', 'method')):
                engine.replace_plant(_build_plant(values, path))
            state['params'] = values
            state['limits'] = Limits(values['max_velocity'], values['max_torque'])
            result.parameter_changes += 1

    def advance_to(t_ns):
        while now_ns() < t_ns:
            apply_due_changes()
            if not engine.step(state['params']['command_timeout']):
                raise CommandRefused(f'the model left its validity at t = {engine.time:.6f} s: '
                                     f'{engine.fault}')
            result.steps += 1

    def diff(key, recorded, computed):
        d = abs(recorded - computed)
        if not d <= result.max_diff[key]:   # NaN counts as a difference
            result.max_diff[key] = d if math.isfinite(d) else math.inf

    try:
        for topic, _type, t_ns, msg in bag.messages(present):
            advance_to(t_ns)
            if now_ns() != t_ns:
                result.problems.append(f'{topic} at {t_ns} ns is not on the model time grid')
                continue
            plant = engine.plant
            if topic in output_of:
                result.outputs += 1
                kind = output_of[topic]
                if kind == 'tip/deflection':
                    diff('tip deflection (m)', msg.data, plant.tip_deflection)
                elif kind == 'hub/torque':
                    diff('hub torque (N m)', msg.data, plant.hub_torque)
                else:
                    diff('joint position (rad)', msg.position[0], plant.hub_angle)
                    diff('joint velocity (rad/s)', msg.velocity[0], plant.hub_rate)
                    diff('joint effort (N m)', msg.effort[0], plant.hub_torque)
                continue
            apply_due_changes()
            kind, limits, now = command_of[topic], state['limits'], engine.time
            # the same acceptance as SimNode._on_cmd_* (engine.py holds the rules)
            try:
                if kind == 'reset':
                    engine.reset()
                elif kind == 'hub/cmd_velocity':
                    engine.drive.command_velocity(check_velocity(msg.data, limits), now)
                elif kind == 'hub/cmd_torque':
                    engine.drive.command_torque(check_torque(msg.data, limits), now)
                else:
                    requested = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                    start = max(now, (requested - origin) * 1e-9) if requested else now
                    engine.drive.command_trajectory(
                        trajectory_profile(msg, start, plant.hub_angle, limits))
            except CommandRefused as err:
                result.problems.append(f'recorded command on {topic} at {t_ns} ns refused now: {err}')
                continue
            state['accepted'] += 1
            result.commands += 1
    except CommandRefused as err:
        result.problems.append(str(err))
    return result


# -- replay over DDS -----------------------------------------------------------------------

def replay(bag, options, ros_args) -> int:
    import rclpy
    from rclpy.duration import Duration as Span
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    topics = _topic_names(bag, options.topics)
    messages = list(bag.messages(topics))          # raises BagError for a missing topic
    if options.clock:
        messages = [m for m in messages if m.topic != '/clock']
    if not messages:
        raise BagError(f'{bag.path}: no messages to replay on the chosen topics')
    t0 = messages[0].log_time_ns + int(round(options.start * 1e9))
    messages = [m for m in messages if m.log_time_ns >= t0]
    if not messages:
        raise BagError(f'{bag.path}: no messages after --start {options.start:g} s')

    import signal
    import threading

    from rclpy.signals import SignalHandlerOptions

    # stop between publications on Ctrl-C / SIGTERM (rclpy's handler would
    # invalidate the context under a publish)
    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())

    def running():
        return not stop.is_set() and rclpy.ok()
    node = rclpy.create_node('replay')
    log = node.get_logger()
    try:
        publishers = {}
        for topic in sorted({m.topic for m in messages}):
            cls = message_class(bag.contents.topics[topic].msg_type)
            publishers[topic] = node.create_publisher(cls, topic, QoSProfile(depth=100))
        clock_pub = node.create_publisher(Clock, '/clock', 10) if options.clock else None
        log.info(f'replaying {len(messages)} messages on {len(publishers)} topics at rate '
                 f'{options.rate:g}' + (' (looping)' if options.loop else ''))
        if options.wait_subscribers > 0:
            end = time.monotonic() + options.wait_subscribers
            while running() and time.monotonic() < end and not all(
                    p.get_subscription_count() > 0 for p in publishers.values()):
                time.sleep(0.05)
            idle = [t for t, p in publishers.items() if p.get_subscription_count() == 0]
            if idle:
                log.warning(f'no subscriber after {options.wait_subscribers:g} s on: {", ".join(idle)}')
        time.sleep(options.delay)
        loops = 0
        while running():
            wall0 = time.monotonic()
            last_clock = None
            for m in messages:
                if options.rate > 0:
                    target = wall0 + (m.log_time_ns - t0) * 1e-9 / options.rate
                    while running() and time.monotonic() < target:
                        time.sleep(min(0.05, max(0.0, target - time.monotonic())))
                if not running():
                    break
                if clock_pub is not None and m.log_time_ns != last_clock:
                    last_clock = m.log_time_ns
                    clock_pub.publish(Clock(clock=_time(m.log_time_ns)))
                publishers[m.topic].publish(m.msg)
            if not running():
                break
            loops += 1
            if not options.loop:
                break
        # the process ends right after: let the subscribers receive the last messages first
        for publisher in [*publishers.values(), *([clock_pub] if clock_pub is not None else [])]:
            publisher.wait_for_all_acked(Span(seconds=2.0))
        log.info(f'replayed {loops} time(s) in full' + ('' if running() else '; stopped'))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _time(ns):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main(args=None) -> int:
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if args is None else args)
    options = parse_args(remove_ros_args(argv)[1:])
    try:
        bag = open_bag(options.file)
        contents = bag.contents
        print(contents.describe(), flush=True)
        if contents.truncated:
            print(f'warning: {options.file} was not closed (cut off); replaying the '
                  f'{contents.message_count} messages recovered', file=sys.stderr, flush=True)
        if options.resimulate:
            if options.topics:   # only checked: resimulation uses the model's own topics
                bag.messages(_topic_names(bag, options.topics))
            result = resimulate(bag)
            print(result.report(), flush=True)
            if result.problems:
                return EXIT_DIFFERENT
            if options.tolerance is not None and result.largest > options.tolerance:
                return EXIT_DIFFERENT
            return 0
        return replay(bag, options, argv)
    except BagError as err:
        print(f'replay: error: {err}', file=sys.stderr, flush=True)
        return EXIT_ERROR


if __name__ == '__main__':
    sys.exit(main())
