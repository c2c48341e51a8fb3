"""
The `sim` node's settings as plain values: their cross-checks, and the plant they build.

No ROS here: `SETTINGS` is the one table of them (default, meaning,
range); the node declares each as a ROS parameter, the in-process
`Simulator` takes them as keywords, replay's resimulation reads them back
from a recording; all of them build the plant here.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.model.methods import DEFAULT_METHOD
from flexbeam_sim.model.methods import grid_refusal
from flexbeam_sim.model.methods import MAX_GRID_POINTS
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy
from flexbeam_sim.planning import model_form
from flexbeam_sim.sim import description
from flexbeam_sim.sim.engine import derive_limits
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import PhysicalLimits


@dataclass(frozen=True)
class Setting:
    """One setting: its default, what it means, and the values it may take."""

    default: object
    text: str
    floating: tuple | None = None     # (lowest, highest) of a float
    integer: tuple | None = None      # (lowest, highest) of an int
    read_only: bool = False           # fixed at start-up
    constraints: str = ''


SETTINGS = {
    'scene': Setting(DEFAULT_SCENE, (
        'Scene YAML (beam and hub, SI units): a path, or a file name in the package config/.')),
    'grid_points': Setting(20, 'Grid cells N along the beam.', integer=(5, 2000)),
    'accuracy_target': Setting(0.0, (
        'Largest error to meet in the scene at every hub rate up to max_velocity (e.g. 0.01): '
        'the RMS tip deflection error over accuracy_horizon relative to its peak, and the '
        'relative error of the first natural frequency. Picks the cheapest method, grid_points '
        'and time_step that meet both (by config/step_cost.csv), overriding all three. 0 = off.'),
        floating=(0.0, 0.5)),
    'accuracy_horizon': Setting(accuracy.DEFAULT_HORIZON, (
        'Seconds of simulated motion the accuracy_target tip error is judged over (the error '
        'grows with time beyond it); used only with accuracy_target > 0.'),
        floating=(0.01, 1e5)),
    'time_step': Setting(1e-3, 'Model time step, s.', floating=(1e-6, 0.1)),
    'method': Setting(DEFAULT_METHOD, (
        'Beam model (docs/numerics.md). hermite-exact advances held hub rates exactly (no '
        'time error on rate commands and pulses; the torque drive keeps the Gauss step), '
        f"up to grid_points {MAX_GRID_POINTS['hermite-exact'][0]}."),
        constraints='one of: ' + ', '.join(METHODS)),
    'real_time_factor': Setting(1.0, (
        'Simulated seconds per wall second; 0 = as fast as possible (/clock is published '
        'at every factor).'),
        floating=(0.0, 1000.0)),
    'publish_rate': Setting(100.0, (
        'Rate of joint_states, tip/deflection and hub/torque in simulation time, Hz '
        '(at most one output per model step); the control period in lockstep.'),
        floating=(0.01, 1e5)),
    'marker_rate': Setting(30.0, (
        'Rate of beam/marker in simulation time, Hz; 0 = off. A viewer needs no more '
        'than its frame rate.'), floating=(0.0, 1e5)),
    'clock_rate': Setting(100.0, (
        'Rate of /clock in simulation time, Hz (at every real_time_factor): '
        'the resolution of use_sim_time timers in other nodes.'), floating=(1.0, 1e5)),
    'lockstep': Setting(False, (
        'Advance one control period (1 / publish_rate), publish, then wait for the next '
        'velocity or torque command.')),
    'record': Setting('', 'MCAP file to record to; empty = off. Read at start-up.'),
    'max_velocity': Setting(0.0, (
        'Largest accepted hub rate command, rad/s; 0 = derived from the scene (below the first '
        'natural frequency, rate jumps bounded; logged at start-up). The value in force is '
        'in diagnostics (drive: max velocity).'),
        floating=(0.0, 1000.0)),
    'max_torque': Setting(0.0, (
        'Largest accepted hub torque command, N m; 0 = derived from the scene (the torque step '
        'that keeps the tip inside the validity limit; logged at start-up). The value in force '
        'is in diagnostics (drive: max torque).'),
        floating=(0.0, 1e4)),
    'command_timeout': Setting(0.0, (
        'Simulation seconds a velocity/torque command is held; then rate 0 / torque 0. '
        '0 = forever.'),
        floating=(0.0, 1e6)),
    'frame_id': Setting('world', 'Frame of beam/marker (the hub axis at the origin).'),
    'stop_time': Setting(0.0, (
        'Pause when simulation time reaches this, s; 0 = never. Raise it to resume.'),
        floating=(0.0, 1e9)),
    'diagnostics_period': Setting(1.0, 'Wall seconds between diagnostics.',
                                  floating=(0.01, 60.0)),
    'beam_segments': Setting(description.DEFAULT_SEGMENTS, (
        'Rigid pieces K of the beam in robot_description and joint_states (a bend and a '
        'stretch joint each, computed from the deformed beam; sim/description.py); 0 = the '
        'hub joint only. Read-only: fixed at start-up.'), integer=(0, description.MAX_SEGMENTS),
        read_only=True),
    'publish_clock': Setting(True, (
        'Publish /clock; false leaves it to another simulator on the graph (one clock for '
        'several arms). Read-only: fixed at start-up.'), read_only=True),
    'allow_integration_in_goal_trajectories': Setting(False, (
        'FollowJointTrajectory goals and hub/trajectory: as the JTC parameter, points may '
        'leave positions out (integrated from velocities or accelerations: the rate ramps '
        'between points); false refuses them, as JTC does.')),
    'allow_nonzero_velocity_at_trajectory_end': Setting(False, (
        'FollowJointTrajectory goals and hub/trajectory: as the JTC parameter, the last point '
        'may have a non-zero velocity (a goal then stops at the last position; hub/trajectory '
        'keeps the velocity).')),
    'allow_scene_change': Setting(True, (
        'Whether `scene` may be set at run time (any peer on the graph can set parameters); '
        'false locks it. Read-only: fixed at start-up.'), read_only=True),
}
# Read once, at start-up: a change at run time is refused.
STARTUP_ONLY = ('record',)

# Settings that change the compiled model: a change rebuilds the plant.
MODEL_SETTINGS = ('accuracy_target', 'scene', 'grid_points', 'time_step', 'method')


def complete(given: dict) -> dict:
    """Give every setting: as given (an int where a float is meant as a float), else default."""
    values = {name: s.default for name, s in SETTINGS.items()}
    for name, value in given.items():
        setting = SETTINGS.get(name)
        if setting is not None and type(setting.default) is float and type(value) is int:
            value = float(value)
        values[name] = value
    return values


def check_values(settings: dict) -> str | None:
    """
    Say which setting is unknown, of the wrong type or out of its range (None if none).

    What ROS checks by the parameter descriptors, for users without ROS.
    """
    for name, value in settings.items():
        setting = SETTINGS.get(name)
        if setting is None:
            return f"unknown setting '{name}'; one of {', '.join(SETTINGS)}"
        kind = type(setting.default)
        if type(value) is not kind:
            return f'{name} must be a {kind.__name__}, got {value!r}'
        bounds = setting.floating or setting.integer
        if bounds is not None and not (bounds[0] <= value <= bounds[1]
                                       and not (kind is float and math.isnan(value))):
            return f'{name} {value!r} is outside its range {bounds[0]:g} … {bounds[1]:g}'
    return None


def check(settings: dict) -> str | None:
    """Cross-field and string checks (numeric ranges are the parameter descriptors' job)."""
    if settings['method'] not in METHODS:
        return f"method '{settings['method']}' unknown; choose one of {', '.join(METHODS)}"
    if not settings['frame_id']:
        return 'frame_id must not be empty'
    return grid_refusal(settings['method'], settings['grid_points'])


def model_keys(*settings: dict) -> tuple:
    """Give the settings the compiled model depends on, for any of `settings`."""
    # the accuracy target judges the scene up to the largest accepted rate, over its horizon
    judged = any(s.get('accuracy_target', 0.0) > 0.0 for s in settings)
    return MODEL_SETTINGS + (('max_velocity', 'accuracy_horizon') if judged else ())


def model_changed(old: dict, new: dict) -> bool:
    """Tell whether going from `old` to `new` rebuilds the model."""
    return any(old.get(k) != new.get(k) for k in model_keys(old, new))


def accuracy_choice(settings: dict, scene) -> accuracy.Choice | None:
    """Give the method, grid and step the accuracy target picks for the scene (None if off)."""
    if settings['accuracy_target'] > 0.0:
        # a recording made before the horizon was a setting judged the thesis's span
        horizon = settings.get('accuracy_horizon', accuracy.DEFAULT_HORIZON)
        rate = settings['max_velocity'] or derived_max_velocity(scene)
        return accuracy.choose(settings['accuracy_target'], scene, rate, horizon=horizon)
    return None


def linear_limit(target: float) -> float:
    """Give the tip / L past which the linear beam's own error exceeds `target` (0: none known)."""
    if target <= 0.0:
        return 0.0
    try:
        return model_form.deflection_for(target)
    except model_form.ModelFormError:
        return 0.0


def derived_max_velocity(scene) -> float:
    """Give the max_velocity a 0 derives for the scene, on the default grid."""
    physics = PhysicalLimits.of(Plant(scene, 20, 1e-3), VALIDITY_LIMIT)
    return derive_limits(Limits(0.0, 0.0), physics).limits.max_velocity


def build_plant(settings: dict, scene_path: str = '') -> Plant:
    """
    Build the plant the settings describe; `scene_path` (if given) stands for `scene`.

    With an accuracy target, its pick replaces grid_points, time_step and
    method.  Raises ValueError (scene.ParameterError included) naming what
    is wrong.
    """
    scene = load_scene(scene_path or settings['scene'])
    choice = accuracy_choice(settings, scene)
    if choice is not None:
        return Plant(scene, choice.grid_points, choice.time_step, choice.method)
    return Plant(scene, settings['grid_points'], settings['time_step'], settings['method'])


def limits(settings: dict) -> Limits:
    """Give the limits as set: a 0 is derived from the scene by the engine."""
    return Limits(settings['max_velocity'], settings['max_torque'])
