"""
Recording a `sim` node to MCAP, in-process (nothing is lost to a busy DDS).

`NodeRecording(node, path)` opens the file (an unwritable path raises
`RecordingError` here, before the run), registers every output topic and
every command topic under its resolved name, and taps the node:

- every publication (``node.output_taps``) is written with log time = the
  message's simulation-clock stamp;
- every accepted command (``node.command_taps``) is written on its own topic
  with log time = the simulation time at which it takes effect (it acts on
  the step that starts at that time);
- every refused command is written on ``~/recording/rejected_commands``
  (std_msgs/String holding JSON: topic, reason, value where it has one),
  and every call of ``~/reset`` on ``~/recording/reset`` (std_msgs/Empty)
  when it took effect: streams no node publishes, so they go under the
  node's own name (`RECORDED_AS`; older recordings have them at
  ``<ns>/rejected_commands`` and ``<ns>/reset``, and the ``topics``
  record says where, so readers go through it);
- the settings in effect are written as a metadata record ``parameters``
  at start, on every parameter change and when a model rebuilt beside the
  running one takes over (the node calls `write_parameters`; with the
  simulation time, in ns of the recording's clock, and the number of
  accepted commands before, so that resimulation can replay the change
  exactly).  A model change takes effect at the swap, not when it was set
  (flexbeam_sim/sim/rebuild.py): its record is the one at the swap.

Values in the ``parameters`` record are JSON texts (MCAP metadata is
str -> str), so types survive: ``json.loads(record['time_step'])``.

A steady timer flushes the open chunk; ``close()`` (called by the node's
``destroy_node``) writes the summary.

A write that fails (a full disk, ENOSPC, or any OSError) stops the
recording and only the recording: the file is closed as it stands (a cut-off
recording that ``replay --recover`` makes whole), the error is logged once,
``status()`` reports it as ERROR in the node's diagnostics, and the
simulation goes on.
"""
from __future__ import annotations

import json

from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.bag.writer import RecordingError
from flexbeam_sim.sim.status import ERROR
from flexbeam_sim.sim.status import OK
from flexbeam_sim.sim.status import Status
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty
from std_msgs.msg import Float64
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

__all__ = ['NodeRecording', 'RecordingError', 'COMMAND_TOPICS', 'REJECTED_TOPIC',
           'RECORDED_AS', 'PARAMETERS_RECORD', 'TOPICS_RECORD']

COMMAND_TOPICS = {
    'hub/cmd_velocity': Float64,
    'hub/cmd_torque': Float64,
    'hub/trajectory': JointTrajectory,
    'reset': Empty,          # a call of the ~/reset service, when it took effect
    'follow_joint_trajectory': JointTrajectory,   # an action goal's trajectory (JTC rules)
    'joint_commands': JointState,   # refused only: an accepted one is its hub/cmd_* Float64
}
REJECTED_TOPIC = 'rejected_commands'
# Under the node's private name: nothing on a graph publishes or subscribes there, so
# `ros2 bag play` of a recording cannot put a reset or a refusal where anything listens.
RECORDED_AS = {'reset': '~/recording/reset', REJECTED_TOPIC: '~/recording/rejected_commands',
               # an action goal is no topic anywhere on the graph
               'follow_joint_trajectory': '~/recording/follow_joint_trajectory'}
PARAMETERS_RECORD = 'parameters'
TOPICS_RECORD = 'topics'          # relative name -> resolved name
FLUSH_PERIOD = 0.5                # s of wall time between flushes of the open chunk


class NodeRecording:
    def __init__(self, node, path, *, flush_period: float = FLUSH_PERIOD,
                 chunk_size: int = 256 * 1024):
        self._node = node
        self.path = str(path)
        self._closed = False
        self._timer = None
        self.failure = ''         # why the recording stopped early, '' while it runs
        self.recorder = McapRecorder(
            self.path, chunk_size=chunk_size, flush_interval=flush_period,
            metadata={'recorded_by': 'flexbeam_sim sim',
                      'node': node.get_fully_qualified_name()})
        try:
            self._names = {}
            for relative, publisher in node.output_publishers.items():
                name = publisher.topic_name
                self.recorder.add_topic(name, publisher.msg_type,
                                        getattr(publisher, 'qos_profile', None))
                self._names[relative] = name
            for relative, msg_type in COMMAND_TOPICS.items():
                name = node.resolve_topic_name(RECORDED_AS.get(relative, relative))
                self.recorder.add_topic(name, msg_type)
                self._names[relative] = name
            self._names[REJECTED_TOPIC] = node.resolve_topic_name(RECORDED_AS[REJECTED_TOPIC])
            self.recorder.add_topic(self._names[REJECTED_TOPIC], String)
            self.recorder.write_metadata(TOPICS_RECORD, dict(self._names))
            self.write_parameters()
        except BaseException:
            self.recorder.close()
            raise
        node.output_taps.append(self._on_output)
        node.command_taps.append(self._on_command)
        self._timer = node.create_timer(flush_period, self._flush, clock=node.steady_clock)

    # -- taps -----------------------------------------------------------------------
    def _on_output(self, topic, msg, stamp_ns):
        if not self._closed:
            self._safely(self.recorder.write, self._names[topic], msg, stamp_ns)

    def _on_command(self, topic, msg, accepted, reason):
        if self._closed:
            return
        stamp_ns = self._node.engine.stamp_ns()   # the node holds its lock: time is stable
        if accepted:
            self._safely(self.recorder.write, self._names[topic], msg, stamp_ns)
            return
        refusal = {'topic': self._names[topic], 'reason': reason}
        if hasattr(msg, 'data'):
            refusal['value'] = repr(msg.data)   # repr: NaN and inf are not JSON
        self._safely(self.recorder.write, self._names[REJECTED_TOPIC],
                     String(data=json.dumps(refusal)), stamp_ns)

    def _safely(self, operation, *args):
        """Run a write; a failing disk stops the recording, never the node."""
        try:
            operation(*args)
        except RecordingError as err:
            if self._closed:
                return
            self._closed = True
            self.failure = str(err)
            self.recorder.abandon()
            if self._timer is not None:
                self._timer.cancel()
            self._node.get_logger().error(
                f'recording stopped, the simulation goes on: {err}. What was written is '
                f'readable: replay --recover {self.path} OUT')

    def status(self):
        """Return the recording's part of the node's diagnostics (a status.Status)."""
        values = {'file': self.path, 'messages': self.recorder.message_count}
        if self.failure:
            return Status('recording', ERROR, f'stopped: {self.failure}; the simulation goes '
                          f'on; replay --recover {self.path} OUT makes the file whole', values)
        if self._closed:
            return Status('recording', OK, f'closed: {self.path}', values)
        return Status('recording', OK, f'recording to {self.path}', values)

    def write_parameters(self):
        """Write the node's settings in effect now, at the present simulation time."""
        if self._closed:
            return
        node = self._node
        settings = dict(node.simulator.settings)
        record = {name: json.dumps(value) for name, value in settings.items()}
        record['_time_ns'] = str(node.engine.stamp_ns())
        record['_origin_ns'] = str(node.engine.origin_ns)
        record['_accepted_before'] = str(node.engine.accepted)
        from flexbeam_sim.model.scene import resolve_scene
        try:
            record['_scene_path'] = str(resolve_scene(settings['scene']).resolve())
        except Exception:   # noqa: BLE001 - the node already checked the scene
            pass
        self._safely(self.recorder.write_metadata, PARAMETERS_RECORD, record)

    def _flush(self):
        if not self._closed:
            self._safely(self.recorder.flush)

    # -- end ------------------------------------------------------------------------
    def close(self):
        """Write the summary; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self.recorder.close()

    @property
    def closed(self):
        return self._closed
