"""
The CPU of a lockstep `sim` node waiting: python -m flexbeam_sim.benchmarks.lockstep_idle.

Starts the node from a checkout (--tree, default this one) in lockstep at
real_time_factor 0, connects a controller that never answers (a command
publisher, state subscribers), and prints the node process's CPU per wall
second over --seconds while it waits.  Run it for two checkouts in one go
to compare (the machine may be shared: compare the two, not the figure).
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import time

from flexbeam_sim.benchmarks import sim_process
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

TREE = Path(__file__).resolve().parents[2]


def _cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def idle_cpu(tree: Path, seconds: float) -> float:
    """Give the node's CPU per wall second while it waits for a command (1 = a core)."""
    domain = sim_process.domain()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONPATH': str(tree)}
    sim = subprocess.Popen([sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args',
                            '-p', 'lockstep:=true', '-p', 'real_time_factor:=0.0'],
                           env=env, cwd=tree, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('silent_controller', context=context)
    states = []
    node.create_subscription(JointState, 'joint_states', states.append, 10)
    node.create_subscription(Float64, 'tip/deflection', lambda msg: None, 10)
    node.create_publisher(Float64, 'hub/cmd_torque', 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60.0
        while not states and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        if not states:
            raise RuntimeError('the node never offered a state')
        time.sleep(2.0)     # start-up work done
        cpu, wall = _cpu_seconds(sim.pid), time.monotonic()
        time.sleep(seconds)
        return (_cpu_seconds(sim.pid) - cpu) / (time.monotonic() - wall)
    finally:
        sim.terminate()
        sim.wait(20)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--tree', type=Path, nargs='+', default=[TREE],
                        help='checkouts to run the node from (default: this one)')
    parser.add_argument('--seconds', type=float, default=10.0)
    options = parser.parse_args(argv)
    for tree in options.tree:
        share = idle_cpu(tree.resolve(), options.seconds)
        print(f'{tree}: {100 * share:.1f} % of a core while waiting for a command '
              f'({options.seconds:g} s)', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
