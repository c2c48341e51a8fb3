"""
Read a recording's signals for identification (identify/signals.py) from an MCAP file.

Any rosbag2 MCAP recording with the hub state (sensor_msgs/JointState) and
a tip signal (any message with a `data` number: std_msgs/Float64, Float32)
will do; a `sim` recording also gives its commands, its model step and its
clock origin (the `parameters` record).  Topic names are relative and
found by their ending: '/ns/tip/deflection' answers 'tip/deflection'
('/ns/truth/tip/deflection' extends it and loses); with several arms in
one file ('/left/...', '/right/...') give the namespace.  Times become seconds
from the simulation's start (a `sim` recording) or the first message.
The hub angle is taken relative to its first sample (the arm at rest).
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import json

from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.identify.signals import Command
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.identify.signals import Recording
from flexbeam_sim.identify.signals import Series
from flexbeam_sim.identify.signals import TIP_MEANINGS
import numpy as np

PARAMETERS_RECORD = 'parameters'     # as nodes/recording.py writes it


@dataclass(frozen=True)
class Topics:
    """The recording's topic names, relative (or absolute) as in the file."""

    joint_states: str = 'joint_states'
    tip: str = 'tip/deflection'
    joint: str = 'hub'
    commands: dict = field(default_factory=lambda: {
        'velocity': 'hub/cmd_velocity', 'torque': 'hub/cmd_torque',
        'trajectory': 'hub/trajectory', 'reset': 'reset'})


def resolve(present, name: str, namespace: str, path) -> str | None:
    """Give the recorded name for `name`, None if absent; several candidates raise."""
    if namespace:
        name = namespace.rstrip('/') + '/' + name.lstrip('/')
        if not name.startswith('/'):
            name = '/' + name
    if name in present:
        return name
    matches = [t for t in present if t.endswith('/' + name.lstrip('/'))]
    if not matches:
        return None
    # '/truth/tip/deflection' extends '/tip/deflection': the arm's own topic is the shorter
    own = [t for t in matches if not any(o != t and t.endswith(o) for o in matches)]
    if len(own) > 1:
        raise IdentifyError(f'{path}: {name} is recorded for several arms '
                            f"({', '.join(sorted(own))}): give the arm's namespace")
    return own[0]


def read_recording(path, topics: Topics = Topics(), tip_meaning: str = 'deflection',
                   namespace: str = '') -> Recording:
    """Read one MCAP recording; a refusal (BagError, IdentifyError) names what is missing."""
    if tip_meaning not in TIP_MEANINGS:
        raise IdentifyError(f"tip signal meaning must be one of {', '.join(TIP_MEANINGS)}, "
                            f'got {tip_meaning!r}')
    bag = open_bag(path)
    present = list(bag.contents.topics)
    notes = [bag.contents.describe()] if bag.contents.truncated or bag.contents.damage else []
    joint = resolve(present, topics.joint_states, namespace, path)
    tip = resolve(present, topics.tip, namespace, path)
    if tip is None:
        raise IdentifyError(f'{path}: no tip signal topic {topics.tip!r} (topics: '
                            f"{', '.join(sorted(present)) or 'none'}); give it with --tip-topic")
    commands = {kind: resolve(present, name, namespace, path)
                for kind, name in topics.commands.items()}
    commands = {kind: name for kind, name in commands.items() if name is not None}
    records = [data for name, data in bag.contents.metadata if name == PARAMETERS_RECORD]
    origin = int(records[0]['_origin_ns']) if records else (bag.contents.start_time_ns or 0)
    step = grid = method = None
    if records:
        values = {k: json.loads(v) for k, v in records[0].items() if not k.startswith('_')}
        step, grid, method = values.get('time_step'), values.get('grid_points'), values.get(
            'method')
    wanted = [t for t in [joint, tip, *commands.values()] if t is not None]
    columns = {'hub_angle': ([], []), 'hub_rate': ([], []), 'hub_torque': ([], [])}
    tips_t, tips = [], []
    taken = []
    kinds = {name: kind for kind, name in commands.items()}
    for topic, msg_type, log_ns, msg in bag.messages(wanted):
        t = (log_ns - origin) * 1e-9
        if topic == tip:
            if not hasattr(msg, 'data'):
                raise IdentifyError(f'{path}: {tip} holds {msg_type}; the tip signal must be a '
                                    'number message (std_msgs/Float64 or Float32)')
            tips_t.append(t)
            tips.append(float(msg.data))
        elif topic == joint:
            _joint_sample(msg, topics.joint, columns, t, path)
        else:
            taken.append(_command(kinds[topic], msg, t, origin))
    signals = {}
    if tips:
        signals['tip'] = Series('tip', tip, np.array(tips_t), np.array(tips))
    for name, (ts, ys) in columns.items():
        if ts:
            y = np.array(ys)
            if name == 'hub_angle':
                y = y - y[0]
            signals[name] = Series(name, joint, np.array(ts), y)
    return Recording(str(path), signals, taken, tip_meaning, step, grid, method, notes)


def _joint_sample(msg, joint, columns, t, path):
    names = list(msg.name)
    if joint in names:
        j = names.index(joint)
    elif len(msg.position) == 1:
        j = 0
    else:
        raise IdentifyError(f'{path}: joint_states has no joint {joint!r} (joints: '
                            f"{', '.join(names)}); give the hub's joint name")
    for name, values in (('hub_angle', msg.position), ('hub_rate', msg.velocity),
                         ('hub_torque', msg.effort)):
        if len(values) > j:
            columns[name][0].append(t)
            columns[name][1].append(float(values[j]))


def _command(kind, msg, t, origin) -> Command:
    if kind == 'trajectory':
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        relative = stamp - origin if stamp else 0
        last = msg.points[-1].time_from_start if msg.points else None
        length = last.sec + last.nanosec * 1e-9 if last is not None else 0.0
        return Command(t, kind, msg, max(relative, 0), max(t, relative * 1e-9) + length)
    if kind == 'reset':
        return Command(t, kind, None)
    return Command(t, kind, float(msg.data))


__all__ = ['BagError', 'Topics', 'read_recording']
