"""
A JTC-shaped goal through the simulator's FollowJointTrajectory action, recorded.

    python -m flexbeam_sim.tools.jtc_example [--record out/jtc_example.mcap] [--rate 4]

What MoveIt's simple controller manager sends a joint_trajectory_controller:
a goal on joint_trajectory_controller/follow_joint_trajectory whose points
give positions and velocities at increasing times (here a rest-to-rest
move of the hub by 0.05 rad in 3 s, sampled at 0.25 s, with a goal
tolerance).  The simulator (started in this process, recording) follows it
by JTC's rules; the feedback and the result are printed; the recording can
be replayed and resimulated (replay FILE --resimulate).  Where ros2_control
is installed, launch/ros2_control.launch.py drives the same simulator
through a real joint_trajectory_controller instead.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import threading
import time

from builtin_interfaces.msg import Duration
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.nodes.spinning import events_executor
from flexbeam_sim.nodes.spinning import spin_until
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

MOVE = 0.05         # rad
DURATION = 3.0      # s
SAMPLE = 0.25       # s between points


def rest_to_rest(move: float, duration: float, sample: float) -> JointTrajectory:
    """Sample a cycloid from 0 to `move` (rest at both ends) as a planner's points."""
    msg = JointTrajectory(joint_names=['hub'])
    n = int(round(duration / sample))
    for i in range(1, n + 1):
        t = i * sample
        s = t / duration
        p = move * (s - math.sin(2 * math.pi * s) / (2 * math.pi))
        v = move / duration * (1 - math.cos(2 * math.pi * s))
        ns = int(round(t * 1e9))
        msg.points.append(JointTrajectoryPoint(
            positions=[p], velocities=[0.0 if i == n else v],
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    return msg


def main(argv=None) -> int:
    flags = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    flags.add_argument('--record', default='out/jtc_example.mcap',
                       help='MCAP file to record to (must not exist)')
    flags.add_argument('--rate', type=float, default=4.0, help='real-time factor')
    args = flags.parse_args(argv)
    try:
        from control_msgs.action import FollowJointTrajectory
        from control_msgs.msg import JointTolerance
    except ImportError:
        print('jtc_example: control_msgs is not installed', file=sys.stderr)
        return 1
    Path(args.record).parent.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    sim = SimNode(parameter_overrides=[Parameter('record', value=args.record),
                                       Parameter('real_time_factor', value=args.rate)])
    client = Node('jtc_example')
    stop = threading.Event()
    sim_executor, client_executor = events_executor(), SingleThreadedExecutor()
    sim_executor.add_node(sim)
    client_executor.add_node(client)
    threads = [threading.Thread(target=spin_until, args=(e, stop), daemon=True)
               for e in (sim_executor, client_executor)]
    for thread in threads:
        thread.start()
    try:
        action = ActionClient(client, FollowJointTrajectory,
                              'joint_trajectory_controller/follow_joint_trajectory')
        if not action.wait_for_server(timeout_sec=10.0):
            print('jtc_example: no action server', file=sys.stderr)
            return 1
        goal = FollowJointTrajectory.Goal(trajectory=rest_to_rest(MOVE, DURATION, SAMPLE))
        goal.goal_tolerance = [JointTolerance(name='hub', position=1e-6)]
        feedback = []
        sent = action.send_goal_async(goal, feedback_callback=feedback.append)
        while not sent.done():
            time.sleep(0.01)
        handle = sent.result()
        print(f'goal of {len(goal.trajectory.points)} points: '
              f'{"accepted" if handle.accepted else "rejected"}')
        if not handle.accepted:
            return 1
        result = handle.get_result_async()
        while not result.done():
            time.sleep(0.01)
        outcome = result.result()
        worst = max((abs(f.feedback.error.positions[0]) for f in feedback), default=0.0)
        print(f'result: status {outcome.status}, error_code {outcome.result.error_code} '
              f'({outcome.result.error_string}); {len(feedback)} feedback messages, '
              f'largest position error {worst:.3g} rad; hub at '
              f'{sim.engine.plant.hub_angle:.6f} rad')
        print(f'recorded to {args.record}: ros2 run flexbeam_sim replay {args.record} '
              '--resimulate')
        return 0 if outcome.result.error_code == 0 else 1
    finally:
        stop.set()
        for thread in threads:
            thread.join(timeout=5.0)
        sim_executor.shutdown()
        client_executor.shutdown()
        sim.destroy_node()
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
