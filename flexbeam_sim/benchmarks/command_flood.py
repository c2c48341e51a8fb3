"""
Command intake of the `sim` node under a flood: python -m flexbeam_sim.benchmarks.command_flood.

Starts the node as `ros2 run` would (its own process, real time), publishes
hub/cmd_velocity from this process at each RATE for SECONDS, each second
ending with a burst of BURST messages back to back, and reads the node's
count of commands taken (accepted or refused) from its diagnostics; the
publisher's queue is DEPTH deep (reliable, KEEP_LAST).  After the flood, one
more command half a second later shows what the flood lost after its last
delivered one.  Prints sent, taken, lost, the middleware's message-lost
events the node counted, and the messages it counted missed by the gaps in
the publisher's sequence numbers (nodes/intake.py).
The ROS domain is ROS_DOMAIN_ID, else one derived from the pid.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.benchmarks import sim_process
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64


def flood(rate: float, seconds: float, burst: int, depth: int = 1000) -> dict:
    domain = sim_process.domain()
    namespace = f'/flood{os.getpid()}_{int(rate)}'
    sim = sim_process.start_sim(domain, namespace, ['diagnostics_period:=0.2'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('flood', namespace=namespace, context=context)
    seen = {}

    def on_diagnostics(msg):
        for status in msg.status:
            for kv in status.values:
                seen[kv.key] = kv.value
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    publisher = node.create_publisher(Float64, 'hub/cmd_velocity', depth)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60.0
        while ('accepted commands' not in seen or publisher.get_subscription_count() == 0) \
                and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)

        def taken():
            return int(seen['accepted commands']) + int(seen['refused commands'])

        def missed():
            return sum(int(v) for k, v in seen.items() if k.startswith('missed on'))
        # the first command the node takes is the baseline of its count: not in the flood
        first = taken()
        publisher.publish(Float64(data=0.0))
        while taken() == first and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        before, missed_before = taken(), missed()
        sent = 0
        start = time.monotonic()
        for second in range(int(seconds)):
            for i in range(int(rate)):
                publisher.publish(Float64(data=0.001 * (i % 100)))
                sent += 1
                target = start + second + (i + 1) / rate
                while time.monotonic() < target:
                    pass
            for _ in range(burst):
                publisher.publish(Float64(data=0.0))
                sent += 1
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        publisher.publish(Float64(data=0.0))
        sent += 1
        end = time.monotonic() + 10.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if taken() - before + missed() - missed_before >= sent:
                break
        end = time.monotonic() + 1.0       # one more report for the loss counts
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        accepted, counted = taken() - before, missed() - missed_before
    finally:
        sim_process.stop_sim(sim)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    lost_reported = sum(int(v) for k, v in seen.items() if k.startswith('lost on'))
    return {'rate': rate, 'sent': sent, 'accepted': accepted, 'lost': sent - accepted,
            'lost_reported': lost_reported, 'missed': counted}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    p.add_argument('--rate', type=float, nargs='+', default=[1000.0, 5000.0, 10000.0])
    p.add_argument('--seconds', type=float, default=5.0)
    p.add_argument('--burst', type=int, default=200)
    p.add_argument('--depth', type=int, default=1000, help="the publisher's queue depth")
    a = p.parse_args(argv)
    print('| rate (Hz) | burst each second | publisher depth | sent | taken | lost | '
          'node reports lost | node counts missed |')
    print('|---|---|---|---|---|---|---|---|')
    for rate in a.rate:
        r = flood(rate, a.seconds, a.burst, a.depth)
        print(f"| {rate:g} | {a.burst} | {a.depth} | {r['sent']} | {r['accepted']} | "
              f"{r['lost']} | {r['lost_reported']} | {r['missed']} |", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
