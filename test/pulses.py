"""A held-rate pulse as the trajectory node sends it: pairs of points, positions and velocities."""
from builtin_interfaces.msg import Duration
from flexbeam_sim.planning.edges import held_rate_points
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint


def pulse(times, rates, angle=0.0, joint='hub'):
    """Return a JointTrajectory holding rates[i] from times[i] (s) on, from the hub at `angle`."""
    msg = JointTrajectory(joint_names=[joint])
    for ns, p, v in held_rate_points(times, rates, angle):
        msg.points.append(JointTrajectoryPoint(
            positions=[p], velocities=[v],
            time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9)))
    return msg
