"""
`replay FILE`: republish an MCAP recording, or resimulate it.

    ros2 run flexbeam_sim replay run.mcap [--rate 2] [--start 1.5] [--topics /tip/deflection ...]
                                          [--loop] [--clock] [--delay 0.5] [--commands]
                                          [--wait-subscribers 10]
    ros2 run flexbeam_sim replay run.mcap --resimulate [--tolerance 1e-12]

Replay publishes every recorded output topic (or the ``--topics`` chosen)
with its recorded type, on its recorded name, on the recorded schedule (log times)
scaled by ``--rate`` (0 = as fast as possible), starting ``--start`` seconds
into the recording; ``--loop`` starts over at the end; ``--clock`` publishes
``/clock`` from the recording's log times (the recorded ``/clock`` topic is
then left out).  A file cut off by a hard kill is replayed up to its last
complete chunk, and replay says how much it recovered.

The recorded commands (``hub/cmd_velocity``, ``hub/cmd_torque``,
``hub/trajectory``, and the ``~/reset`` calls, recorded on
``<node>/recording/reset``; ``<ns>/reset`` in older recordings) are left
out unless ``--commands`` is given: a simulator running on the same names
would execute them.

    ros2 run flexbeam_sim replay --recover killed.mcap recovered.mcap

writes a complete, indexed copy of a recording whose writer was killed
(bag/recover.py), which rosbags, ``ros2 bag`` and Foxglove open, and says
what it recovered.

``--resimulate`` needs no ROS graph: it rebuilds the model from the recorded
parameters, feeds the recorded accepted commands and resets through the same
``Engine.command`` the ``sim`` node runs, at the simulation times they took
effect, applies the recorded parameter changes, and compares tip deflection,
hub torque, the joint state and the model's validity with the recording at
every recorded time, through validity faults and the resets that cleared
them (flexbeam_sim/sim/resimulate.py says how).  It prints the largest
difference per quantity; with identical parameters they are 0.  Exit status
3 on a problem (a recorded command refused now, a fault at another step) or
if a difference exceeds ``--tolerance`` (if given).

Errors (not MCAP, corrupt, a topic that is not in the file, not a ``sim``
recording for ``--resimulate``): a message on stderr and exit status 1.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import message_class
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.recover import recover
from flexbeam_sim.nodes.recording import PARAMETERS_RECORD
from flexbeam_sim.nodes.recording import TOPICS_RECORD
from flexbeam_sim.sim.resimulate import COMMAND_TOPICS
from flexbeam_sim.sim.resimulate import Comparison
from flexbeam_sim.sim.resimulate import OUTPUT_TOPICS
from flexbeam_sim.sim.resimulate import ParameterRecord
from flexbeam_sim.sim.resimulate import resimulate as run_resimulation

EXIT_ERROR = 1
EXIT_DIFFERENT = 3
MAX_SECONDS = (2**63 - 1) / 1e9     # a recording's log times are int64 nanoseconds
MAX_WAIT = 86400.0                  # s: a day
LIMITS = {'--start': 'log times are int64 nanoseconds: no recording is longer',
          '--delay': 'a day', '--wait-subscribers': 'a day'}


def parse_args(argv):
    p = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n\n')[0])
    p.add_argument('file', nargs='?', help='MCAP recording')
    p.add_argument('--rate', type=float, default=1.0,
                   help='playback speed factor (default 1; 0 = as fast as possible)')
    p.add_argument('--start', type=float, default=0.0,
                   help='start this many seconds into the recording (default 0)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    p.add_argument('--loop', action='store_true', help='start over at the end')
    p.add_argument('--clock', action='store_true',
                   help='publish /clock from the recording (recorded /clock is left out)')
    p.add_argument('--delay', type=float, default=0.5,
                   help='wall seconds to wait for discovery before the first message '
                        '(default 0.5)')
    p.add_argument('--wait-subscribers', type=float, default=0.0, metavar='SECONDS',
                   help='first wait up to this long until every replayed topic has a subscriber')
    p.add_argument('--commands', action='store_true',
                   help='also republish the recorded commands (hub/cmd_velocity, hub/cmd_torque, '
                        'hub/trajectory): a simulator listening would execute them')
    p.add_argument('--recover', nargs=2, metavar=('IN', 'OUT'),
                   help='write OUT, a complete indexed copy of the recording IN that a hard kill '
                        'cut off, and report what it holds; nothing is published')
    p.add_argument('--resimulate', action='store_true',
                   help='rerun the model on the recorded commands and compare, without DDS')
    p.add_argument('--tolerance', type=float, default=None,
                   help='with --resimulate: exit 3 if a difference exceeds this')
    a = p.parse_args(argv)
    if (a.file is None) == (a.recover is None):
        p.error('give one recording FILE, or --recover IN OUT')
    for name, value, most in (('--rate', a.rate, math.inf), ('--start', a.start, MAX_SECONDS),
                              ('--delay', a.delay, MAX_WAIT),
                              ('--wait-subscribers', a.wait_subscribers, MAX_WAIT)):
        if not (math.isfinite(value) and value >= 0):
            p.error(f'{name} must be a finite number >= 0, got {value}')
        if value > most:
            p.error(f'{name} {value:g} is more than the {most:g} it may be ({LIMITS[name]})')
    if a.tolerance is not None and not (math.isfinite(a.tolerance) and a.tolerance >= 0):
        p.error(f'--tolerance must be a finite number >= 0, got {a.tolerance} '
                '(a NaN tolerance would pass any difference)')
    return a


def _topic_names(bag, wanted):
    """
    Return the recorded names for the requested ones.

    'tip/deflection' finds '/ns/tip/deflection' if unique.
    """
    if wanted is None:
        return None
    present = list(bag.contents.topics)
    names = []
    for name in wanted:
        if name in present:
            names.append(name)
            continue
        matches = [t for t in present if t.endswith('/' + name.lstrip('/'))]
        # 'tip/deflection' also ends '/ns/truth/tip/deflection': the shortest is the one meant
        shortest = [t for t in matches if len(t) == min(map(len, matches))]
        if len(shortest) == 1:
            names.append(shortest[0])
        else:
            names.append(name)   # bag.messages raises, naming the topics present
    return names


# -- resimulation (flexbeam_sim/sim/resimulate.py does the work) -------------------------

def _parameter_records(bag):
    records = []
    for name, data in bag.contents.metadata:
        if name == PARAMETERS_RECORD:
            try:
                values = {k: json.loads(v) for k, v in data.items() if not k.startswith('_')}
                records.append(ParameterRecord(
                    int(data['_time_ns']), int(data['_accepted_before']), values,
                    data.get('_scene_path', ''), int(data['_origin_ns'])))
            except (ValueError, KeyError) as err:    # MCAP metadata has no checksum
                raise BagError(f'{bag.path}: parameters record {len(records) + 1} is damaged '
                               f'({type(err).__name__}: {str(err)[:80]}): cannot '
                               f'resimulate') from None
    if not records:
        raise BagError(f'{bag.path} has no parameters record: not recorded by the sim node '
                       f'(cannot resimulate)')
    return records


def resimulate(bag) -> Comparison:
    """Resimulate a recording of the `sim` node (see flexbeam_sim/sim/resimulate.py)."""
    records = _parameter_records(bag)
    topics = dict(next((d for n, d in bag.contents.metadata if n == TOPICS_RECORD), {}))
    if not topics:
        raise BagError(f'{bag.path} has no topics record: not recorded by the sim node')
    relative = {topics[k]: k for k in (*COMMAND_TOPICS, *OUTPUT_TOPICS) if k in topics}
    present = [t for t in relative if t in bag.contents.topics]
    return run_resimulation(records, ((relative[m.topic], m.log_time_ns, m.msg)
                                      for m in bag.messages(present)))


# -- replay over DDS -----------------------------------------------------------------------

def command_topics(bag) -> set:
    """Return the recorded names of the commands the sim node executes (from the topics record)."""
    record = dict(next((d for n, d in bag.contents.metadata if n == TOPICS_RECORD), {}))
    names = {record[k] for k in COMMAND_TOPICS if k in record}
    if not record:   # not recorded by the sim node: go by the relative names
        names = {t for t in bag.contents.topics
                 if any(t == '/' + k or t.endswith('/' + k) for k in COMMAND_TOPICS)}
    return names & set(bag.contents.topics)


def replay(bag, options, ros_args) -> int:
    import rclpy
    from rclpy.duration import Duration as Span
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    topics = _topic_names(bag, options.topics)
    commands = command_topics(bag)
    if not options.commands:
        asked = sorted(set(topics or ()) & commands)
        if asked:
            raise BagError(f'{", ".join(asked)}: recorded commands, which a live simulator '
                           f'would execute; add --commands to republish them')
        topics = [t for t in (topics or bag.contents.topics) if t not in commands]
    messages = list(bag.messages(topics))          # raises BagError for a missing topic
    if bag.contents.undecodable:
        print(f'warning: {bag.path}: {bag.contents.undecodable} damaged messages do not '
              f'decode as their type and are left out', file=sys.stderr, flush=True)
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
                idle_topics = ', '.join(idle)
                waited = options.wait_subscribers
                log.warning(f'no subscriber after {waited:g} s on: {idle_topics}')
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
        if options.recover:
            print(recover(*options.recover).describe(), flush=True)
            return 0
        bag = open_bag(options.file)
        contents = bag.contents
        print(contents.describe(), flush=True)
        if contents.truncated:
            print(f'warning: {options.file} was not closed (cut off); replaying the '
                  f'{contents.message_count} messages recovered', file=sys.stderr, flush=True)
        if contents.damage:
            print(f'warning: {options.file} is damaged: {len(contents.damage)} piece(s) skipped '
                  f'(first at byte {contents.damage[0][0]}: {contents.damage[0][1]}); replaying '
                  f'the {contents.message_count} intact messages', file=sys.stderr, flush=True)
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
