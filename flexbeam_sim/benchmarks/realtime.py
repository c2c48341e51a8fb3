"""
Real-time factor and jitter of the `sim` node: python -m flexbeam_sim.benchmarks.realtime.

One run measures, on the machine as it is:

1. the model alone, stepped one by one and through `Engine.advance`
   (several steps at once), the ceiling the node is measured against;
2. the node as fast as it can (real_time_factor 0) in the cases of issue 11,
   each without and with a subscriber in a second process (without one, a
   publisher skips the transport; with one, every message crosses DDS):
   N = 20 with outputs at 100 Hz and a /clock subscriber (reliable, depth
   1000, as the other rows' subscribers; then a use_sim_time node, whose
   /clock subscription is rclpy's own, best effort and depth 1; then a
   subscriber to every topic, where the node can skip no output), N = 200
   with outputs at 1 kHz and a subscriber to every topic;
3. the example controller (`pd_controller`, its own process) closing the
   loop in lockstep at 1 kHz with N = 40, when the node has `lockstep`;
   beside each subscriber run, the CPU time per wall second of the node's
   stepping thread and of the listener process: on a machine of two cores
   a stepping thread well under 1 waits for a core, not for the node;
4. a cProfile of case 2's first row, grouped by where the time goes;
5. at real_time_factor 1, the inter-arrival times of tip/deflection at
   100 Hz and 1 kHz as a subscriber in another process sees them.

Parameters the node does not declare are left out, so the same script
measures an older node (run it with PYTHONPATH at that checkout) for a
before/after comparison.  DDS runs on a domain taken from the same pool
as the tests (test/ros_domains.py), on localhost only.
"""
from __future__ import annotations

import argparse
import cProfile
from dataclasses import dataclass
import importlib.util
import os
from pathlib import Path
import pstats
import statistics
import subprocess
import sys
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.nodes import sim_node
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.sim.engine import Engine
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

LISTENER = r"""
import sys, time, rclpy
from rclpy.node import Node
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from visualization_msgs.msg import Marker
namespace, which = sys.argv[1], sys.argv[2]
rclpy.init()
# 'sim_time': a node that follows the simulator's clock; its /clock
# subscription is rclpy's own (best effort, depth 1), as any use_sim_time node's
from rclpy.parameter import Parameter
node = Node('realtime_benchmark_listener', namespace=namespace, parameter_overrides=[
    Parameter('use_sim_time', value=which == 'sim_time')])
arrivals = []
def on_tip(msg):
    arrivals.append(time.perf_counter())
topics = {'all': ((JointState, 'joint_states'), (Float64, 'tip/deflection'),
                  (Float64, 'hub/torque'), (Marker, 'beam/marker'), (Clock, '/clock'),
                  (DiagnosticArray, 'diagnostics')),
          'clock': ((Clock, '/clock'),), 'sim_time': (),
          'tip': ((Float64, 'tip/deflection'),)}[which]
for msg_type, topic in topics:
    callback = on_tip if topic == 'tip/deflection' else (lambda m: None)
    node.create_subscription(msg_type, topic, callback, 1000)
print('ready', flush=True)
ready_cpu = time.process_time()
try:
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
except BaseException:
    pass
gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
print(' '.join(f'{g:.7f}' for g in gaps), flush=True)
print(time.process_time() - ready_cpu, flush=True)     # CPU s since ready, all threads
"""

GROUPS = (   # (label, substrings of 'file:function' that belong to it), first match wins
    ('hub torque (model)', ('fd.py:_torque', 'fd.py:_spin_product', 'fd.py:_inertia')),
    ('validity check', ('plant.py:validity',)),
    ('several steps at once', ('transition.py:',)),
    ('numerical step (single)', ('fd.py:', 'banded.py:', 'lapack', 'csr_matvec',
                                 'plant.py:step', 'engine.py:step')),
    ('building the marker', ('messages.py:beam_marker', 'plant.py:beam_shape', 'Point')),
    ('rclpy publish', ('publish',)),
)


def _domain() -> int:
    """Take a DDS domain from the tests' pool, so the benchmark never hears a test."""
    path = Path(__file__).resolve().parents[2] / 'test' / 'ros_domains.py'
    if 'ROS_DOMAIN_ID' in os.environ or not path.exists():
        return int(os.environ.get('ROS_DOMAIN_ID', '0'))
    spec = importlib.util.spec_from_file_location('ros_domains', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.take_domain()


def _environment(domain: int) -> dict:
    return {**os.environ, 'ROS_DOMAIN_ID': str(domain),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def model_only(grid_points: int, time_step: float, duration: float, several: int) -> float:
    """Measure simulated s per wall s of the plant at a held rate, `several` steps a call."""
    from flexbeam_sim.sim.engine import Engine
    from flexbeam_sim.sim.engine import Limits
    engine = Engine(Plant(load_scene('scenes/thesis.yaml'), grid_points, time_step),
                    Limits(10.0, 10.0))
    engine.command('velocity', 0.3)
    steps = int(round(duration / time_step))
    start = time.perf_counter()
    if several == 1 or not hasattr(engine, 'advance'):
        for _ in range(steps):
            engine.step()
    else:
        for _ in range(steps // several):
            engine.advance(several)
    return duration / (time.perf_counter() - start)


def roundoff(grid_points: int, time_step: float, steps: int, several: int) -> float:
    """Give the largest tip difference, several-step against one by one, over its peak."""
    from flexbeam_sim.sim.engine import Engine
    from flexbeam_sim.sim.engine import Limits
    runs = []
    for chunk in (1, several):
        engine = Engine(Plant(load_scene('scenes/thesis.yaml'), grid_points, time_step),
                        Limits(10.0, 10.0))
        engine.command('velocity', 0.3)
        tips = []
        for _ in range(steps // several):
            if chunk == 1:
                for _ in range(several):
                    engine.step()
            else:
                engine.advance(several)
            tips.append(engine.plant.tip_deflection)
        runs.append(tips)
    peak = max(abs(v) for v in runs[0])
    return max(abs(a - b) for a, b in zip(*runs)) / peak


def _overrides(values: dict) -> list:
    return [Parameter(k, value=v) for k, v in values.items() if k in sim_node.PARAMETERS]


class Run:
    """A SimNode in this process, a listener in another, on one domain."""

    def __init__(self, domain: int, params: dict, listen: str | None, tag: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.namespace = f'/realtime_benchmark_{os.getpid()}_{tag}'
        self.listener = None
        if listen:
            self.listener = subprocess.Popen(
                [sys.executable, '-c', LISTENER, self.namespace, listen],
                stdout=subprocess.PIPE, text=True, env=_environment(domain))
            self.listener.stdout.readline()
        self.node = SimNode(context=self.context, namespace=self.namespace,
                            parameter_overrides=_overrides(params))
        # the executor `ros2 run flexbeam_sim sim` spins (older nodes: the single-threaded one)
        make = getattr(sim_node, 'events_executor', getattr(sim_node, 'make_executor', None))
        self.executor = (make(self.context) if make
                         else SingleThreadedExecutor(context=self.context))
        self.executor.add_node(self.node)
        if listen:   # let discovery match the listener before timing
            watched = '/clock' if listen in ('clock', 'sim_time') else 'tip/deflection'
            deadline = time.monotonic() + 10.0
            while self.node.output_publishers[watched].get_subscription_count() == 0 \
                    and time.monotonic() < deadline:
                time.sleep(0.05)

    def spin_until(self, sim_time: float, time_step: float, wall_limit: float = 600.0):
        end = time.monotonic() + wall_limit
        while self.node.simulation_time < sim_time - 0.5 * time_step \
                and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.1)

    def close(self) -> list[float]:
        """Stop everything; the listener's tip inter-arrival times (s)."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        gaps = []
        self.listener_cpu = 0.0
        if self.listener is not None:
            self.listener.terminate()
            out, _ = self.listener.communicate(timeout=30)
            lines = out.splitlines() + ['', '0']
            gaps = [float(g) for g in lines[0].split()]
            self.listener_cpu = float(lines[1])
        return gaps


@dataclass
class NodeRate:
    factor: float           # simulated s per wall s
    stepping_cpu: float     # CPU s of the node's stepping thread per wall s
    listener_cpu: float     # CPU s of the listener process per wall s of the run


def node_rate(domain, grid_points, time_step, publish_rate, duration, listen, tag,
              profile=None) -> NodeRate:
    run = Run(domain, {'real_time_factor': 0.0, 'stop_time': duration,
                       'grid_points': grid_points, 'time_step': time_step,
                       'publish_rate': publish_rate}, listen, tag)
    try:
        run.node.engine.command('velocity', 0.3)    # keep the beam moving
        start, cpu = time.perf_counter(), time.thread_time()
        if profile is not None:
            profile.enable()
        run.spin_until(duration, time_step)
        if profile is not None:
            profile.disable()
        wall = time.perf_counter() - start
        cpu = time.thread_time() - cpu
    finally:
        run.close()
    return NodeRate(run.node.simulation_time / wall, cpu / wall, run.listener_cpu / wall)


def lockstep_rate(domain, grid_points, time_step, rate, duration, tag) -> float | None:
    """Real-time factor of the node closing the loop with pd_controller in lockstep."""
    if 'lockstep' not in sim_node.PARAMETERS:
        return None
    run = Run(domain, {'real_time_factor': 0.0, 'stop_time': duration, 'lockstep': True,
                       'scene': 'scenes/thesis.yaml', 'grid_points': grid_points,
                       'time_step': time_step, 'publish_rate': rate}, None, tag)
    controller = subprocess.Popen(
        [sys.executable, '-m', 'flexbeam_sim.nodes.pd_controller', '--ros-args',
         '-r', f'__ns:={run.namespace}'], env=_environment(domain),
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 30.0
        while run.node.simulation_time == 0.0 and time.monotonic() < deadline:
            run.executor.spin_once(timeout_sec=0.01)   # the handshake, not timed
        start = time.perf_counter()
        t0 = run.node.simulation_time
        run.spin_until(duration, time_step)
        return (run.node.simulation_time - t0) / (time.perf_counter() - start)
    finally:
        os.killpg(controller.pid, 2)
        controller.wait(timeout=30)
        run.close()


def jitter(domain, publish_rate, duration, tag) -> list[float]:
    run = Run(domain, {'real_time_factor': 1.0, 'grid_points': 20,
                       'publish_rate': publish_rate}, 'tip', tag)
    try:
        run.node.engine.command('velocity', 0.3)
        end = time.monotonic() + duration
        while time.monotonic() < end:
            run.executor.spin_once(timeout_sec=0.01)
    finally:
        gaps = run.close()
    return gaps[1:]        # the first gap straddles discovery


def _percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def print_profile(profile: cProfile.Profile, top: int) -> None:
    stats = pstats.Stats(profile)
    total = sum(entry[2] for entry in stats.stats.values())     # own time of every function
    shares = {label: 0.0 for label, _ in GROUPS}
    shares['other (executor, timers, Python)'] = 0.0
    rows = []
    for (filename, _, function), entry in stats.stats.items():
        key = f'{Path(filename).name}:{function}'
        rows.append((entry[2], key))
        for label, needles in GROUPS:
            if any(n in key for n in needles):
                shares[label] += entry[2]
                break
        else:
            shares['other (executor, timers, Python)'] += entry[2]
    print(f'  where the time goes (own time, {total:.2f} s profiled):')
    for label, seconds in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f'    {label:<36} {100 * seconds / total:5.1f} %')
    print(f'  top {top} functions by own time:')
    for seconds, key in sorted(rows, reverse=True)[:top]:
        print(f'    {100 * seconds / total:5.1f} %  {key}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=10.0,
                        help='simulated seconds per fast run')
    parser.add_argument('--jitter-duration', type=float, default=10.0,
                        help='wall seconds per jitter run')
    parser.add_argument('--time-step', type=float, default=1e-3, help='model step, s')
    parser.add_argument('--skip', nargs='*', default=[],
                        choices=['model', 'node', 'lockstep', 'profile', 'jitter'])
    args = parser.parse_args(argv)
    domain = _domain()
    dt, duration = args.time_step, args.duration
    package = Path(sim_node.__file__).resolve().parents[1]
    print(f'flexbeam_sim from {package}; dt = {dt * 1e3:g} ms; domain {domain}; '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start')
    if 'model' not in args.skip:
        print('\nmodel alone (simulated s per wall s, held rate 0.3 rad/s):')
        print(f"{'N':>5} {'one by one':>11} {'10 per call':>12} {'100 per call':>13}")
        for n in (20, 40, 200):
            print(f'{n:>5} {model_only(n, dt, duration, 1):>11.1f} '
                  f'{model_only(n, dt, duration, 10):>12.1f} '
                  f'{model_only(n, dt, duration, 100):>13.1f}', flush=True)
        if hasattr(Engine, 'advance'):
            steps = int(round(duration / dt))
            print(f'several-step against one by one, {steps} steps in calls of 10, '
                  'largest tip difference / peak:')
            for n in (20, 40, 200):
                print(f'{n:>5} {roundoff(n, dt, steps, 10):.2e}', flush=True)
    if 'node' not in args.skip:
        print(f'\nnode, real_time_factor 0, {duration:g} s simulated per run '
              '(simulated s per wall s):')
        print(f"{'case':<52} {'no subscriber':>14} {'subscriber':>11}   "
              'CPU per wall s with the subscriber: stepping thread, listener')
        # the second row: a viewer on every topic, where no output can be skipped
        cases = ((20, 100.0, 'clock', 'N = 20, outputs 100 Hz, /clock subscriber'),
                 (20, 100.0, 'sim_time', 'N = 20, outputs 100 Hz, a use_sim_time node'),
                 (20, 100.0, 'all', 'N = 20, outputs 100 Hz, every topic'),
                 (200, 1000.0, 'all', 'N = 200, outputs 1 kHz, every topic'))
        alone_at = {}
        for n, rate, listen, label in cases:
            if (n, rate) not in alone_at:
                alone_at[n, rate] = node_rate(domain, n, dt, rate, duration, None, f'{n}a{listen}')
            alone = alone_at[n, rate]
            heard = node_rate(domain, n, dt, rate, duration, listen, f'{n}b{listen}')
            print(f'{label:<52} {alone.factor:>14.1f} {heard.factor:>11.1f}   '
                  f'{heard.stepping_cpu:.2f}, {heard.listener_cpu:.2f}', flush=True)
    if 'lockstep' not in args.skip:
        factor = lockstep_rate(domain, 40, dt, 1000.0, duration, 'lock')
        print('\npd_controller in lockstep, N = 40, 1 kHz: '
              + ('node has no lockstep' if factor is None else f'{factor:.2f} x real time'))
    if 'profile' not in args.skip:
        print(f'\ncProfile of N = 20, outputs 100 Hz, /clock subscriber, {duration:g} s:')
        profile = cProfile.Profile()
        node_rate(domain, 20, dt, 100.0, duration, 'clock', 'prof', profile)
        print_profile(profile, 12)
    if 'jitter' not in args.skip:
        print(f'\nreal_time_factor 1, tip/deflection inter-arrival in another process, '
              f'{args.jitter_duration:g} s each (ms):')
        print(f"{'rate':>8} {'messages':>9} {'median':>8} {'p99':>8} {'max':>8}")
        for rate in (100.0, 1000.0):
            gaps = jitter(domain, rate, args.jitter_duration, f'j{int(rate)}')
            if not gaps:
                print(f'{rate:>8g} no messages')
                continue
            print(f'{rate:>8g} {len(gaps) + 1:>9} {1e3 * statistics.median(gaps):>8.3f} '
                  f'{1e3 * _percentile(gaps, 0.99):>8.3f} {1e3 * max(gaps):>8.3f}', flush=True)
    print(f'\nload average {os.getloadavg()[0]:.2f} at the end')
    return 0


if __name__ == '__main__':
    sys.exit(main())
