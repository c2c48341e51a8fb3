"""Achieved real-time factor of the `sim` node: python -m flexbeam_sim.benchmarks.realtime

Runs the node as fast as it can (real_time_factor 0) for a fixed simulated
duration, with every output topic published at each rate asked for, and
prints simulated seconds per wall second.  "model only" steps the plant
without ROS, the ceiling the node's overhead is measured against.  With
--subscriber a second process subscribes to every output, so the messages
really cross DDS (without it a publisher with no reader skips the transport).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import resolve_scene
from flexbeam_sim.nodes.sim_node import SimNode
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

SUBSCRIBER = r'''
import sys, rclpy
from rclpy.node import Node
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from visualization_msgs.msg import Marker
rclpy.init()
node = Node('realtime_benchmark_listener', namespace=sys.argv[1])
for msg_type, topic in ((JointState, 'joint_states'), (Float64, 'tip/deflection'),
                        (Float64, 'hub/torque'), (Marker, 'beam/marker'), (Clock, '/clock'),
                        (DiagnosticArray, 'diagnostics')):
    node.create_subscription(msg_type, topic, lambda m: None, 100)
print('ready', flush=True)
try:
    rclpy.spin(node)
except Exception:
    pass
'''


def model_only(grid_points: int, time_step: float, duration: float) -> float:
    plant = Plant(load_beam(resolve_scene('')), grid_points, time_step)
    steps = int(round(duration / time_step))
    start = time.perf_counter()
    for _ in range(steps):
        plant.step_velocity(0.3)
    return duration / (time.perf_counter() - start)


def node_rate(grid_points: int, time_step: float, publish_rate: float, duration: float,
              namespace: str, subscriber: bool) -> tuple[float, str]:
    context = rclpy.Context()
    rclpy.init(context=context)
    listener = None
    try:
        if subscriber:
            listener = subprocess.Popen([sys.executable, '-c', SUBSCRIBER, namespace],
                                        stdout=subprocess.PIPE, text=True)
            listener.stdout.readline()
        node = SimNode(context=context, namespace=namespace, parameter_overrides=[
            Parameter('real_time_factor', value=0.0), Parameter('stop_time', value=duration),
            Parameter('grid_points', value=grid_points), Parameter('time_step', value=time_step),
            Parameter('publish_rate', value=publish_rate)])
        if subscriber:   # let discovery match the listener before timing
            deadline = time.monotonic() + 10.0
            while node._outputs['joint_states'].get_subscription_count() == 0 \
                    and time.monotonic() < deadline:
                time.sleep(0.05)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.engine.drive.command_velocity(0.3, 0.0)   # keep the beam moving
        start = time.perf_counter()
        while node.simulation_time < duration - 0.5 * time_step:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - start
        drops = node._slips
        executor.shutdown()
        node.destroy_node()
        return duration / wall, f'{drops}'
    finally:
        if listener is not None:
            listener.terminate()
            listener.wait()
        rclpy.shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='simulated seconds per run')
    parser.add_argument('--time-step', type=float, default=1e-3, help='model step, s')
    parser.add_argument('--grid', type=int, nargs='+', default=[20, 200], help='grid points N')
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0],
                        help='publish rates, Hz')
    parser.add_argument('--subscriber', action='store_true',
                        help='subscribe to every output from a second process')
    args = parser.parse_args(argv)
    print(f'sim node, real_time_factor 0, dt = {args.time_step * 1e3:g} ms, '
          f'{args.duration:g} s simulated per run, '
          f"{'with' if args.subscriber else 'without'} a subscriber; "
          'figures are simulated s per wall s')
    header = f"{'N':>5} {'publish (Hz)':>13} {'node':>8} {'model only':>11}"
    print(header)
    print('-' * len(header))
    for n in args.grid:
        ceiling = model_only(n, args.time_step, args.duration)
        for rate in args.rates:
            achieved, _ = node_rate(n, args.time_step, rate, args.duration,
                                    f'/realtime_benchmark_{os.getpid()}', args.subscriber)
            print(f'{n:>5} {rate:>13g} {achieved:>8.2f} {ceiling:>11.2f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
