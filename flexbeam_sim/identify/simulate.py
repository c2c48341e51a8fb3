"""
What the simulator says a recording should have shown, for one scene.

The recorded commands go through the engine (sim/engine.py) at the times
they took effect, as resimulation feeds them (sim/resimulate.py); the
measured signals come out of the sensors' own sampling and delay
(sim/sensors.py) with the noise, bias and encoder counts left out (the fit
adds the biases itself, parameters.py).  So the fit runs the very model
the `sim` node runs, not a second one.

The tip signal is what the recording's tip topic measures: the deflection
(m), the bending strain at the root surface (root moment times half the
thickness over EI), or the transverse tip acceleration (m/s^2: the second
difference of (r0 + L) theta + w(L) over the last two model steps).

A recording with no commands (a real arm's, with only the hub state) is
driven by its measured hub angle: a smoothing spline through the samples,
sent as one trajectory with positions and velocities (`angle_drive`).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from dataclasses import replace
from types import SimpleNamespace

from flexbeam_sim.identify.parameters import without_noise
from flexbeam_sim.identify.signals import Command
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.identify.signals import new_samples
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.sim import jtc
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.sensors import Sensors
import numpy as np

# The fit replays commands the arm took: the simulator's own acceptance
# limits (derived from the scene being fitted) must not refuse them.
FIT_LIMITS = Limits(1000.0, 1.0e4)


@dataclass(frozen=True)
class Discretization:
    grid_points: int = 8
    time_step: float = 1e-3
    method: str = 'hermite'


@dataclass
class Prediction:
    values: dict            # signal name -> array at the recording's sample times
    fault: str | None = None
    steps: int = 0


def _tip_reader(meaning: str, plant: Plant):
    beam = plant.beam
    if meaning == 'deflection':
        return lambda: plant.tip_deflection
    if meaning == 'strain':
        if beam.thickness <= 0.0:
            raise IdentifyError(f'{plant.scene.source}: a strain signal needs beam.thickness '
                                '(the distance of the gauge from the neutral axis is half of it)')
        per_moment = 0.5 * beam.thickness / (beam.youngs_modulus * beam.second_moment)
        return lambda: plant.root_moment * per_moment
    if meaning == 'acceleration':
        arm = beam.hub_radius + beam.length
        dt2 = plant.time_step ** 2
        last = deque([0.0, 0.0, 0.0], maxlen=3)

        def acceleration():
            last.append(arm * plant.hub_angle + plant.tip_deflection)
            return (last[2] - 2.0 * last[1] + last[0]) / dt2
        return acceleration
    raise IdentifyError(f'unknown tip signal meaning {meaning!r}')


def simulate(scene, recording, disc: Discretization, delay_steps: int | None = None,
             names=None) -> Prediction:
    """Run `scene` on the recording's commands; predict `names` (default: all its signals)."""
    names = list(recording.signals) if names is None else list(names)
    dt = disc.time_step
    plant = Plant(replace(scene, sensors=None), disc.grid_points, dt, disc.method)
    engine = Engine(plant, FIT_LIMITS)
    # a measured angle may end mid-motion: the hub then holds its last rate
    engine.jtc_options = jtc.Options(allow_nonzero_velocity_at_trajectory_end=True)
    sensors = None
    if scene.sensors is not None:
        sensors = Sensors(without_noise(scene.sensors, delay_steps), dt)
    tip = _tip_reader(recording.tip_meaning, plant)
    view = SimpleNamespace(hub_angle=0.0, hub_rate=0.0, tip_deflection=0.0)

    def look():
        view.hub_angle, view.hub_rate = plant.hub_angle, plant.hub_rate
        view.tip_deflection = tip()
        return view

    if sensors is not None:
        sensors.restart(look(), 0, 0.0)
    # every sample of every signal, in step order
    steps, which, index = [], [], []
    for i, name in enumerate(names):
        k = np.rint(recording.signals[name].t / dt).astype(np.int64)
        steps.append(k)
        which.append(np.full(k.size, i))
        index.append(np.arange(k.size))
    steps, which, index = (np.concatenate(a) for a in (steps, which, index))
    order = np.argsort(steps, kind='stable')
    steps, which, index = steps[order].tolist(), which[order].tolist(), index[order].tolist()
    values = [np.empty(recording.signals[n].t.size) for n in names]
    commands = sorted(recording.commands, key=lambda c: c.t)
    command_steps = [int(round(c.t / dt)) for c in commands]
    fault = None
    o, c, k = 0, 0, 0
    last = steps[-1] if steps else 0
    samples = _sample_steps(scene, dt, last, recording.tip_meaning)
    s = 0
    while True:
        if o < len(steps) and steps[o] == k:
            measured = sensors.measure(engine.steps) if sensors is not None else look()
            while o < len(steps) and steps[o] == k:
                name = names[which[o]]
                values[which[o]][index[o]] = (
                    plant.hub_torque if name == 'hub_torque' else
                    measured.tip_deflection if name == 'tip' else getattr(measured, name))
                o += 1
        if k >= last:
            break
        while c < len(commands) and command_steps[c] <= k:
            _command(engine, commands[c])
            c += 1
        # up to the next step anything happens at: the engine may take the stretch at once
        ahead = steps[o] if o < len(steps) else last
        if c < len(commands):
            ahead = min(ahead, max(command_steps[c], k + 1))
        if samples is None:
            ahead = k + 1
        else:
            while s < len(samples) and samples[s] <= k:
                s += 1
            if s < len(samples):
                ahead = min(ahead, samples[s])
        if not engine.advance(ahead - k):
            fault = f'{engine.fault} at t = {engine.time:.3f} s'
            break
        k = ahead
        if sensors is not None:
            sensors.observe(look(), engine.steps, engine.time)
    if fault is not None:       # the rest holds the last values: a large, finite residual
        for i in range(len(names)):
            done = np.array(steps[:o])[np.array(which[:o]) == i]
            filled = len(done)
            values[i][filled:] = values[i][filled - 1] if filled else 0.0
    return Prediction(dict(zip(names, values)), fault, engine.steps)


def _sample_steps(scene, dt, last, meaning):
    """
    Give the steps the sensors sample at, or None when every step matters.

    The sensors' rule (sim/sensors.py): a sample every 1/rate s, at the
    first model step at or after it.  Every step matters when the sensors
    sample at every step or the tip signal is an acceleration (a second
    difference over steps).
    """
    if meaning == 'acceleration':
        return None
    if scene.sensors is None:
        return []
    rate = scene.sensors.rate
    if not np.isfinite(rate):
        return None
    period = 1.0 / rate
    count = int(last * dt / period) + 2
    return np.ceil(np.arange(count) * period / dt - 1e-6).astype(np.int64).tolist()


def _command(engine: Engine, command: Command) -> None:
    try:
        engine.command(command.kind, command.value, command.stamp_ns)
    except CommandRefused as err:
        raise IdentifyError(f'the recorded {command.kind} command at t = {command.t:.3f} s is '
                            f'refused by the model: {err}') from None


def angle_drive(recording, knot_period: float = 0.01) -> Command:
    """
    Make the measured hub angle the drive: one trajectory through a smoothed angle.

    A smoothing spline (its smoothness chosen by generalized cross-validation)
    takes the encoder's counts and noise out, so the prescribed hub does not
    jolt the beam at every count.  The trajectory starts at the hub (angle 0):
    the recorded angle's zero is an offset the fit finds (parameters.py).
    """
    from scipy.interpolate import make_smoothing_spline
    series = recording.signals['hub_angle']
    t, y = new_samples(series.t, series.y)
    spline = make_smoothing_spline(t, y)
    knots = np.arange(0.0, float(t[-1]) + 0.5 * knot_period, knot_period)
    positions = spline(knots) - spline(0.0)
    velocities = spline.derivative()(knots)
    points = [SimpleNamespace(
        positions=[float(p)], velocities=[float(v)], accelerations=[], effort=[],
        time_from_start=SimpleNamespace(sec=int(s // 1), nanosec=int(round((s % 1) * 1e9))))
        for s, p, v in zip(knots, positions, velocities)]
    points[0].positions = [0.0]
    message = SimpleNamespace(joint_names=['hub'], points=points)
    return Command(0.0, TRAJECTORY, message, 0, float(knots[-1]))
