"""
The simulator's outputs, once: one row per topic.

No ROS here.  Each row says what the output is called (its topic, relative
to the node's namespace), its ROS message type, the setting that gives its
rate (which also says when it comes: sim/schedule.py), the quantities it
carries in message order, which scenes have it, and how it reads them from
the state.  The `Simulator` publishes by this table, the node makes a
publisher per row, the recording registers a topic per row, resimulation
compares the rows that read the state, and the README's outputs table is
written from it (tools/parameter_tables.py): a new output is one row.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from flexbeam_sim.sim import description

# The rate settings, one per schedule of sim/schedule.py; diagnostics come on the wall clock.
STATE, MARKER, CLOCK, DIAGNOSTICS = ('publish_rate', 'marker_rate', 'clock_rate',
                                     'diagnostics_period')
EVERY_SCENE, WITH_SENSORS = 'every scene', 'scenes with sensors'
_UNREAD = object()      # an Instant's quantity not read yet
# Outputs whose topic is absolute whatever the namespace: the diagnostic aggregator
# and rqt_robot_monitor read /diagnostics only (the name stays the recorded key).
ABSOLUTE = {'diagnostics': '/diagnostics'}


class Instant:
    """
    The state at one instant, read once for all the outputs published there.

    Each quantity is read at its first use and kept (plain attributes, not
    functools.cached_property: before Python 3.12 that takes a lock at every
    read, and the lockstep loop reads these at every control period).
    """

    def __init__(self, engine, segments: int = 0):
        self.engine = engine
        self.plant = engine.plant
        self.segments = segments    # beam_segments: the beam joints of joint_states
        self._measured = self._torque = self._mean_torque = self._beam = _UNREAD

    @property
    def measured(self):
        """Give what the sensors deliver (the true state in a scene without sensors)."""
        if self._measured is _UNREAD:
            self._measured = self.engine.measurement()
        return self._measured

    @property
    def torque(self) -> float:
        if self._torque is _UNREAD:
            self._torque = self.plant.hub_torque
        return self._torque

    @property
    def mean_torque(self) -> float:
        """Give the hub torque's mean over the output interval ending here (Engine.mean_torque)."""
        if self._mean_torque is _UNREAD:
            self._mean_torque = self.engine.mean_torque()
        return self._mean_torque

    @property
    def beam(self) -> tuple | None:
        """Give the beam joints' (positions, velocities) (sim/description.py); None if K = 0."""
        if self._beam is _UNREAD:
            # they follow the true beam: no sensor measures its shape
            self._beam = None
            if self.segments:
                positions, velocities = description.arm_joints(self.plant, self.segments)
                self._beam = tuple(positions.tolist()), tuple(velocities.tolist())  # comparable
        return self._beam


def _joint_state(at: Instant) -> tuple:
    m = at.measured
    return m.hub_angle, m.hub_rate, at.torque, at.beam


def _true_joint_state(at: Instant) -> tuple:
    plant = at.plant
    return plant.hub_angle, plant.hub_rate, at.torque, at.beam


def _marker(at: Instant) -> tuple:
    plant = at.plant
    x, v = plant.beam_shape()
    return plant.hub_angle, plant.beam.hub_radius, x, v


@dataclass(frozen=True)
class Output:
    """One output topic (module docstring)."""

    name: str
    message: str            # ROS message type
    rate: str               # the setting that gives its rate: STATE, MARKER, CLOCK, DIAGNOSTICS
    quantities: tuple       # what it carries, in message order, with units
    #                         (a JointState's values end with its beam joints: `Instant.beam`)
    scenes: str             # EVERY_SCENE or WITH_SENSORS
    text: str               # what it is, for the README
    read: Callable[[Instant], tuple] | None = None    # its values; None: the stamp alone
    # a mean over the interval since the state outputs were read last: each reading
    # ends that interval (Engine.mark_interval), in the node and in resimulation alike
    interval: bool = False

    @property
    def topic(self) -> str:
        """Give the topic it is published on (`ABSOLUTE`, else its name)."""
        return ABSOLUTE.get(self.name, self.name)

    def present(self, engine) -> bool:
        """Tell whether the engine's scene has this output."""
        return self.scenes == EVERY_SCENE or engine.sensors is not None


JOINT = ('joint position (rad)', 'joint velocity (rad/s)', 'joint effort (N m)')
OUTPUTS = (
    Output('joint_states', 'sensor_msgs/msg/JointState', STATE, JOINT, EVERY_SCENE,
           'joint `hub` first: angle and rate (as measured in a scene with sensors), effort = '
           "hub torque; then the beam's `beam_bend_i` and `beam_stretch_i` joints "
           '(`beam_segments`; effort 0: passive) for robot_state_publisher', _joint_state),
    Output('tip/deflection', 'std_msgs/msg/Float64', STATE, ('tip deflection (m)',),
           EVERY_SCENE, 'tip deflection, m (as measured in a scene with sensors)',
           lambda at: (at.measured.tip_deflection,)),
    Output('hub/torque', 'std_msgs/msg/Float64', STATE, ('hub torque (N m)',), EVERY_SCENE,
           'torque at the hub, N m: the mean over each publish interval (angular impulse / '
           "period, as a sampled sensor with a hold); `joint_states` effort is the last step's",
           lambda at: (at.mean_torque,), interval=True),
    Output('truth/joint_states', 'sensor_msgs/msg/JointState', STATE, JOINT, WITH_SENSORS,
           'the true hub and beam joints beside the measured ones', _true_joint_state),
    Output('truth/tip/deflection', 'std_msgs/msg/Float64', STATE, ('tip deflection (m)',),
           WITH_SENSORS, 'the true tip deflection beside the measured one',
           lambda at: (at.plant.tip_deflection,)),
    Output('beam/marker', 'visualization_msgs/msg/Marker', MARKER, ('beam shape (m)',),
           EVERY_SCENE, 'LINE_STRIP of the deformed beam in `frame_id`', _marker),
    Output('/clock', 'rosgraph_msgs/msg/Clock', CLOCK, ('simulation time (s)',), EVERY_SCENE,
           'the simulation clock, in every mode (as Gazebo); none with `publish_clock:=false`'),
    Output('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DIAGNOSTICS, (), EVERY_SCENE,
           'on the absolute topic the aggregator reads, each status named `<full node name>: '
           '<part>`; real-time factor, drive (with the limits in force), refusals, validity, '
           'recording, command QoS, graph (ERROR while another node has the same full name)'),
)
BY_NAME = {output.name: output for output in OUTPUTS}
# the outputs that read the state at the control period (the lockstep state)
STATE_OUTPUTS = tuple(o for o in OUTPUTS if o.rate == STATE)

# A recorded message's values in the order of `quantities`, by message type.
FIELDS = {
    'std_msgs/msg/Float64': lambda msg: (msg.data,),
    'sensor_msgs/msg/JointState': lambda msg: (msg.position[0], msg.velocity[0],
                                               msg.effort[0]),
}


def table() -> str:
    """Return the Markdown table of the outputs (README)."""
    rows = ['| topic | type | rate | scenes | what |', '|---|---|---|---|---|']
    for o in OUTPUTS:
        rate = f'`{o.rate}`' + (' (wall s)' if o.rate == DIAGNOSTICS else '')
        rows.append(f"| `{o.topic}` | {o.message.replace('/msg/', '/')} | {rate} | "
                    f'{o.scenes} | {o.text} |')
    return '\n'.join(rows)
