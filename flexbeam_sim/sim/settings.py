"""
The `sim` node's settings as plain values: their cross-checks, and the plant they build.

No ROS here: the node declares the settings as ROS parameters, replay's
resimulation reads them back from a recording; both build the plant here.
"""
from __future__ import annotations

from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.planning import accuracy
from flexbeam_sim.sim.engine import Limits

# Settings that change the compiled model: a change rebuilds the plant.
MODEL_SETTINGS = ('accuracy_target', 'scene', 'grid_points', 'time_step', 'method')


def check(settings: dict) -> str | None:
    """Cross-field and string checks (numeric ranges are the parameter descriptors' job)."""
    if settings['method'] not in METHODS:
        return f"method '{settings['method']}' unknown; choose one of {', '.join(METHODS)}"
    if not settings['frame_id']:
        return 'frame_id must not be empty'
    return None


def model_changed(old: dict, new: dict) -> bool:
    return any(old[k] != new[k] for k in MODEL_SETTINGS)


def grid_and_step(settings: dict) -> tuple[int, float]:
    """grid_points and time_step, or those the accuracy target picks when it is set."""
    if settings['accuracy_target'] > 0.0:
        choice = accuracy.choose(settings['accuracy_target'], settings['method'])
        return choice.grid_points, choice.time_step
    return settings['grid_points'], settings['time_step']


def build_plant(settings: dict, scene_path: str = '') -> Plant:
    """
    Build the plant the settings describe; `scene_path` (if given) stands for `scene`.

    Raises ValueError (scene.ParameterError included) naming what is wrong.
    """
    grid_points, time_step = grid_and_step(settings)
    scene = load_scene(scene_path or settings['scene'])
    return Plant(scene, grid_points, time_step, settings['method'])


def limits(settings: dict) -> Limits:
    return Limits(settings['max_velocity'], settings['max_torque'])
