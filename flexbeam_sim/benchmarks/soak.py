"""
Soak and jitter of the `sim` node: python -m flexbeam_sim.benchmarks.soak --rate 1000 --minutes 3.

Starts the node as `ros2 run` would (a process of its own, real time,
real_time_factor 1, publish_rate RATE), subscribes to joint_states with a
queue deep enough to hold everything, and for MINUTES counts what arrives.
It prints:

- messages received and expected from the first to the last stamp (a gap
  in the stamps is a lost message), and how many of those the node itself
  never published because it fell behind and dropped the backlog (the
  'dropped simulation time' of its diagnostics);
- the inter-arrival time of joint_states on the wall clock at the
  subscriber (median, p99, p99.9, max), the jitter a controller sees;
- the achieved real-time factor: stamp span over wall span;
- the node's resident memory at start and end and its slope (MB/min).

A progress line is printed every 10 s.  The ROS domain is ROS_DOMAIN_ID
(set it to a free one on a shared machine), else one derived from the pid.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.benchmarks import sim_process
import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState


def _rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def soak(rate: float, minutes: float, grid_points: int = 20) -> dict:
    domain = sim_process.domain()
    namespace = f'/soak{os.getpid()}'
    sim = sim_process.start_sim(
        domain, namespace,
        [f'publish_rate:={rate}', 'real_time_factor:=1.0', f'grid_points:={grid_points}'],
        stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('soak_listener', namespace=namespace, context=context)
    arrivals, stamps = [], []

    def on_state(msg):
        arrivals.append(time.perf_counter())
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    node.create_subscription(JointState, 'joint_states', on_state,
                             QoSProfile(depth=int(rate * 2) + 100))
    dropped = {'s': 0.0}

    def on_diagnostics(msg):
        for status in msg.status:
            for kv in status.values:
                if kv.key == 'dropped simulation time (s)':
                    dropped['s'] = float(kv.value)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    # the listener must keep up at 1 kHz itself: the single-threaded executor does not
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    memory = []
    try:
        end_wait = time.monotonic() + 60.0
        while not arrivals and time.monotonic() < end_wait:
            executor.spin_once(timeout_sec=0.1)
        if not arrivals:
            raise RuntimeError('the sim node published nothing within 60 s')
        start = time.monotonic()
        end = start + 60.0 * minutes
        next_report = start + 10.0
        arrivals.clear()
        stamps.clear()
        dropped_before = dropped['s']
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() >= next_report:
                memory.append((time.monotonic() - start, _rss_mb(sim.pid)))
                print(f'  {time.monotonic() - start:6.0f} s: {len(stamps)} messages, '
                      f'node {memory[-1][1]:.1f} MB', flush=True)
                next_report += 10.0
    finally:
        sim_process.stop_sim(sim)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    gaps = np.diff(np.array(arrivals)) * 1e3
    span_ns = stamps[-1] - stamps[0]
    period_ns = 1e9 / rate
    expected = int(round(span_ns / period_ns)) + 1
    t, mb = np.array(memory).T if memory else (np.zeros(1), np.zeros(1))
    slope = float(np.polyfit(t / 60.0, mb, 1)[0]) if len(t) > 2 else float('nan')
    return {
        'rate': rate, 'minutes': minutes, 'received': len(stamps), 'expected': expected,
        'lost': expected - len(set(stamps)),
        'dropped_by_node': int(round((dropped['s'] - dropped_before) * rate)),
        'median_ms': float(np.median(gaps)), 'p99_ms': float(np.percentile(gaps, 99)),
        'p999_ms': float(np.percentile(gaps, 99.9)), 'max_ms': float(np.max(gaps)),
        'real_time_factor': span_ns * 1e-9 / (arrivals[-1] - arrivals[0]),
        'rss_start_mb': float(mb[0]), 'rss_end_mb': float(mb[-1]), 'rss_slope_mb_min': slope,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    p.add_argument('--rate', type=float, nargs='+', default=[100.0, 1000.0],
                   help='publish rates to soak, Hz')
    p.add_argument('--minutes', type=float, default=10.0)
    a = p.parse_args(argv)
    rows = []
    for rate in a.rate:
        print(f'soaking at {rate:g} Hz for {a.minutes:g} min', flush=True)
        rows.append(soak(rate, a.minutes))
    print('| rate (Hz) | minutes | received | expected | missing | of which dropped by the node '
          '| median (ms) | p99 (ms) | '
          'p99.9 (ms) | max (ms) | real-time factor | RSS start/end (MB) | RSS slope (MB/min) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        print(f"| {r['rate']:g} | {r['minutes']:g} | {r['received']} | {r['expected']} | "
              f"{r['lost']} | {r['dropped_by_node']} | {r['median_ms']:.3f} | "
              f"{r['p99_ms']:.3f} | {r['p999_ms']:.3f} | "
              f"{r['max_ms']:.2f} | {r['real_time_factor']:.5f} | "
              f"{r['rss_start_mb']:.1f}/{r['rss_end_mb']:.1f} | {r['rss_slope_mb_min']:+.3f} |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
