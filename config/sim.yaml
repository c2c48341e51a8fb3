# Parameters of the `sim` node (flexbeam_sim.nodes.sim_node), SI units:
#   ros2 run flexbeam_sim sim --ros-args --params-file config/sim.yaml
# Write floating-point values with a decimal point: ROS refuses 1 for a double.
/**:
  ros__parameters:
    scene: beam_thesis.yaml     # a path, or a file name in the package's config/
    grid_points: 20             # N, cells along the beam (>= 5)
    accuracy_target: 0.0      # e.g. 0.01: pick grid_points and time_step for 1 % RMS tip error
    time_step: 0.001            # s; the thesis's step is te/5000 = 0.996 ms
    method: hermite             # hermite | fd-staggered | fd-ghost | thesis
    real_time_factor: 1.0       # 1 = wall clock, k = k times faster, 0 = as fast as possible
    publish_rate: 100.0         # Hz of simulation time, for joint_states, tip, torque, marker
    record: ''                  # MCAP path; empty = no recording
    max_velocity: 0.0           # rad/s, larger commands refused; 0 = derived from the scene
    max_torque: 0.0             # N m, larger commands refused; 0 = derived from the scene
    command_timeout: 0.0        # s of simulation time; then rate 0 / torque 0; 0 = hold forever
    frame_id: world             # frame of beam/marker
    stop_time: 0.0              # s of simulation time at which to pause; 0 = never
    diagnostics_period: 1.0     # wall s between diagnostics
