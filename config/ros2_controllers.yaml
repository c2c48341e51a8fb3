# ros2_control for flexbeam_sim through topics (urdf/flexbeam.ros2_control.xacro):
# launch/ros2_control.launch.py starts the controller manager with this file.
# update_rate = the simulator's publish_rate (100 Hz): TopicBasedSystem publishes a
# command at every update, and a position command turns the hub toward its setpoint
# at the gain times the error times publish_rate (sim/joint_commands.py).
controller_manager:
  ros__parameters:
    update_rate: 100
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController
    hub_velocity_controller:
      type: velocity_controllers/JointGroupVelocityController
    hub_effort_controller:
      type: effort_controllers/JointGroupEffortController

joint_trajectory_controller:
  ros__parameters:
    joints: [hub]
    command_interfaces: [position]
    state_interfaces: [position, velocity]
    action_monitor_rate: 20.0
    allow_partial_joints_goal: false
    allow_integration_in_goal_trajectories: false
    allow_nonzero_velocity_at_trajectory_end: false
    constraints:
      stopped_velocity_tolerance: 0.01
      goal_time: 0.0
      hub:
        trajectory: 0.0
        goal: 0.0

hub_velocity_controller:
  ros__parameters:
    joints: [hub]

hub_effort_controller:
  ros__parameters:
    joints: [hub]
