"""
Simulated recordings of a changed arm, for identification and its tests.

`record` steps a scene (the "true" arm: a shipped scene with parameters
changed) under a few commands with its sensors (noise from the scene's
seed), and writes the outputs at 100 Hz on the `sim` node's topics through
the package's MCAP writer, with a `parameters` record as the node writes
one.  No DDS, so the identification tests stay fast, and the files are
what `ros2 bag` reads.  `quanser_truth` is the Quanser rotary flexible link
with its figures off by 10-20 %, and `lab_motor_arms` the lab drive's arm
and its changed twin, as tools/identify_demo.py and the tests fit them.
"""
from dataclasses import replace
import json

from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.sensors import Noise
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

TIME_STEP = 1e-3
GRID_POINTS = 12
PUBLISH_RATE = 100.0


def smooth_move(angle, duration, knot=0.05):
    """Give a rest-to-rest trajectory message: a cycloid in angle, velocities given."""
    msg = JointTrajectory()
    msg.joint_names = ['hub']
    for t in np.arange(0.0, duration + knot / 2, knot):
        s = t / duration
        point = JointTrajectoryPoint()
        point.positions = [float(angle * (s - np.sin(2 * np.pi * s) / (2 * np.pi)))]
        point.velocities = [float(angle / duration * (1 - np.cos(2 * np.pi * s)))]
        point.time_from_start.sec = int(t)
        point.time_from_start.nanosec = int(round((t % 1) * 1e9))
        msg.points.append(point)
    return msg


def velocity_ramp(peak, ramp=0.2, hold=0.3, start=0.1, steps=20):
    """Give (time, rate) commands: up to `peak` in small steps, hold, down to 0."""
    dt = ramp / steps
    up = [(start + i * dt, peak * (i + 1) / steps) for i in range(steps)]
    down_at = start + ramp + hold
    down = [(down_at + i * dt, peak * (1 - (i + 1) / steps)) for i in range(steps)]
    return [('velocity', t, v) for t, v in up + down]


def record(path, scene, commands, duration, *, scene_name='scenes/noisy_sensors.yaml',
           drop_every=0, namespace='', grid_points=GRID_POINTS):
    """
    Run `scene` under `commands` [(kind, time, value)] for `duration` s; write `path`.

    `drop_every` > 0 leaves out every n-th output message (a lossy recording).
    `grid_points` goes in the parameters record, so a fit runs that model.
    """
    plant = Plant(scene, grid_points, TIME_STEP)
    engine = Engine(plant, Limits(1000.0, 1e4))
    engine.several_at_once = False
    every = int(round(1.0 / (PUBLISH_RATE * TIME_STEP)))
    steps = int(round(duration / TIME_STEP))
    pending = sorted(commands, key=lambda c: c[1])
    ns = namespace
    with McapRecorder(path, overwrite=True) as rec:
        for topic, kind in ((f'{ns}/joint_states', JointState), (f'{ns}/tip/deflection', Float64),
                            (f'{ns}/hub/cmd_velocity', Float64), (f'{ns}/hub/cmd_torque', Float64),
                            (f'{ns}/hub/trajectory', JointTrajectory)):
            rec.add_topic(topic, kind)
        settings = {'scene': scene_name, 'grid_points': grid_points, 'time_step': TIME_STEP,
                    'method': 'hermite', 'accuracy_target': 0.0, 'max_velocity': 1000.0,
                    'max_torque': 1e4, 'command_timeout': 0.0}
        values = {k: json.dumps(v) for k, v in settings.items()}
        values.update(_time_ns='0', _origin_ns='0', _accepted_before='0')
        rec.write_metadata('parameters', values)
        published = 0
        for k in range(steps + 1):
            if k % every == 0:
                published += 1
                if not (drop_every and published % drop_every == 0):
                    _outputs(rec, ns, engine, plant, k)
            if k == steps:
                break
            while pending and round(pending[0][1] / TIME_STEP) <= k:
                kind, t, value = pending.pop(0)
                engine.command(kind, value)
                topic = {'velocity': 'hub/cmd_velocity', 'torque': 'hub/cmd_torque',
                         'trajectory': 'hub/trajectory'}[kind]
                rec.write(f'{ns}/{topic}', value if kind == 'trajectory' else Float64(data=value),
                          engine.stamp_ns())
            assert engine.step(), engine.fault
    return path


def _outputs(rec, ns, engine, plant, k):
    stamp = engine.stamp_ns()
    m = engine.measurement()
    joint = JointState()
    joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    joint.name = ['hub']
    joint.position, joint.velocity = [m.hub_angle], [m.hub_rate]
    joint.effort = [plant.hub_torque]
    rec.write(f'{ns}/joint_states', joint, stamp)
    rec.write(f'{ns}/tip/deflection', Float64(data=m.tip_deflection), stamp)


QUANSER = 'scenes/quanser_rotflex.yaml'


def quanser_truth():
    """Give the "real" Quanser arm: the maker's figures off as a unit's would be."""
    start = load_scene(QUANSER)
    beam = replace(start.beam, youngs_modulus=start.beam.youngs_modulus * 0.88,
                   density=start.beam.density * 1.1, hub_inertia=start.beam.hub_inertia * 1.2)
    friction = replace(start.hub_friction, viscous=start.hub_friction.viscous * 0.85)
    sensors = replace(start.sensors, tip_deflection=Noise(2e-5, 3e-5))
    return replace(start, beam=beam, hub_friction=friction, sensors=sensors, seed=3)


LAB_MOTOR = 'scenes/lab_motor.yaml'
NOISY = 'scenes/noisy_sensors.yaml'
LAB_GRID_POINTS = 6     # coarse, so the lab_motor fit stays short enough for the tests


def lab_motor_arms():
    """
    Give the lab drive's arm (the start) and the "real" one, changed by 10-30 %.

    The arm is read by noisy_sensors' sensors, as a real arm is; the
    current loop's lag is left out (a parameter fewer keeps the fit short).
    The real one: Young's modulus +20 %, density -15 %, hub inertia +25 %,
    viscous friction -20 %, Coulomb friction and breakaway +15 %, other
    sensor biases and noise from another seed.
    """
    lab = load_scene(LAB_MOTOR)
    start = replace(lab, sensors=load_scene(NOISY).sensors, seed=5,
                    actuator=replace(lab.actuator, bandwidth=float('inf')))
    b, f = start.beam, start.hub_friction
    beam = replace(b, youngs_modulus=b.youngs_modulus * 1.2, density=b.density * 0.85,
                   hub_inertia=b.hub_inertia * 1.25)
    friction = replace(f, viscous=f.viscous * 0.8, coulomb=f.coulomb * 1.15,
                       breakaway=f.breakaway * 1.15)
    sensors = replace(start.sensors, tip_deflection=Noise(1e-4, 8e-5),
                      hub_rate=Noise(0.004, 0.0024))
    return start, replace(start, beam=beam, hub_friction=friction, sensors=sensors, seed=11)


def lab_motor_ramps():
    """Give the lab_motor maneuver: velocity ramps to 0.3 rad/s and back, then rest."""
    return velocity_ramp(0.3, ramp=0.1, hold=0.15, steps=10)
