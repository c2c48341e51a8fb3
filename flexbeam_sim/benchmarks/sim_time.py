"""
What a use_sim_time node sees of the simulator's clock, and what stamps do when the factor changes.

    python -m flexbeam_sim.benchmarks.sim_time [--seconds 10]

1. The simulator at real_time_factor 0 (as fast as it can) and a node with
   use_sim_time and a 10 Hz timer: how far simulation time went, how many
   /clock messages the node received of those published, how often its
   timer fired against the periods that passed, and the longest stretch of
   simulation time between two firings.
2. The simulator at real_time_factor 1, then 0, then 1 again: the offset of
   the joint_states stamps from the wall clock at the end of each phase, and
   whether a stamp ever went back.

The figures go to docs/ros_usage.md.  One run is a few tens of seconds.
"""
from __future__ import annotations

import argparse
import time

from flexbeam_sim.benchmarks.sim_process import domain
from flexbeam_sim.benchmarks.sim_process import start_sim
from flexbeam_sim.benchmarks.sim_process import stop_sim


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def use_sim_time_timer(ros_domain: int, seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    namespace = f'/sim_time_{ros_domain}'
    sim = start_sim(ros_domain, namespace, ['real_time_factor:=0.0'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = Node('listener', context=context, parameter_overrides=[
            Parameter('use_sim_time', value=True)])
        clocks, fires = [], []
        node.create_subscription(Clock, '/clock', lambda m: clocks.append(
            m.clock.sec + m.clock.nanosec * 1e-9), 10)
        node.create_timer(0.1, lambda: fires.append(node.get_clock().now().nanoseconds * 1e-9))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        _spin_for(executor, 3.0)       # discovery
        clocks.clear()
        fires.clear()
        _spin_for(executor, seconds)
        span = clocks[-1] - clocks[0] if len(clocks) > 1 else 0.0
        gaps = [b - a for a, b in zip(fires, fires[1:])]
        print(f'real_time_factor 0, {seconds:g} wall s: simulation time went {span:.1f} s '
              f'({span / seconds:.0f}x); /clock received {len(clocks)} of about '
              f'{span * 100:.0f} published (clock_rate 100 Hz); the 10 Hz use_sim_time timer '
              f'fired {len(fires)} times of {span / 0.1:.0f} periods; longest stretch between '
              f'firings {max(gaps, default=0.0):.2f} s of simulation time')
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        stop_sim(sim)


def factor_changes(ros_domain: int, phases) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState
    namespace = f'/factor_{ros_domain}'
    sim = start_sim(ros_domain, namespace, ['real_time_factor:=1.0'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = Node('watcher', namespace=namespace, context=context)
        stamps = []
        node.create_subscription(JointState, 'joint_states', lambda m: stamps.append(
            (time.time(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)), 1000)
        client = AsyncParameterClient(node, f'{namespace}/sim')
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        _spin_for(executor, 3.0)
        assert client.wait_for_services(10.0), 'the simulator did not come up'
        for factor, seconds in phases:
            future = client.set_parameters([Parameter('real_time_factor', value=factor)])
            _spin_for(executor, seconds)
            assert future.done() and future.result().results[0].successful
            # the stream lags at factor 0 (13 000 states a wall second): read
            # the lead once it has caught up, over the phase's last 2 s
            recent = [(w, t) for w, t in stamps if w > stamps[-1][0] - 2.0]
            (w0, t0), (w1, t1) = recent[0], recent[-1]
            print(f'{seconds:g} wall s at real_time_factor {factor:g}: at the end the '
                  f'stamps lead the wall clock by {t1 - w1:+.3f} s; over the last '
                  f'{w1 - w0:.1f} wall s they advanced {(t1 - t0) / (w1 - w0):.3f} s per s')
        went_back = sum(b[1] < a[1] for a, b in zip(stamps, stamps[1:]))
        print(f'stamps that went back: {went_back} of {len(stamps)}')
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        stop_sim(sim)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    args = parser.parse_args(argv)
    ros_domain = domain()
    use_sim_time_timer(ros_domain, args.seconds)
    factor_changes(ros_domain, [(1.0, 4.0), (0.0, 2.0), (1.0, 8.0)])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
