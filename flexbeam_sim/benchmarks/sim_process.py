"""The `sim` node as a child process of a benchmark: its domain, its start and its stop."""
from __future__ import annotations

import os
import signal
import subprocess
import sys


def domain() -> int:
    """Return ROS_DOMAIN_ID if set, else one from the process id (tests lock 1-232)."""
    if os.environ.get('ROS_DOMAIN_ID'):
        return int(os.environ['ROS_DOMAIN_ID'])
    return 150 + os.getpid() % 80


def start_sim(ros_domain: int, namespace: str, parameters: list[str],
              stderr=subprocess.DEVNULL) -> subprocess.Popen:
    """Start `ros2 run flexbeam_sim sim` in a process group of its own, on the loopback only."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_domain),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    arguments = [argument for name in parameters for argument in ('-p', name)]
    return subprocess.Popen(
        [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args', '-r',
         f'__ns:={namespace}', *arguments],
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=stderr)


def stop_sim(process: subprocess.Popen) -> None:
    """Stop the node as Ctrl-C would (its group), and kill it if it does not end."""
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
