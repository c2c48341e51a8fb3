"""
The `sim` node's settings as plain values: their cross-checks, and the plant they build.

No ROS here: the node declares the settings as ROS parameters, replay's
resimulation reads them back from a recording; both build the plant here.
"""
from __future__ import annotations

from flexbeam_sim.model.methods import grid_refusal
from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy
from flexbeam_sim.sim.engine import derive_limits
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import PhysicalLimits

# Settings that change the compiled model: a change rebuilds the plant.
MODEL_SETTINGS = ('accuracy_target', 'scene', 'grid_points', 'time_step', 'method')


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
