# The thesis arm as its sensors see it: an incremental encoder on the hub,
# a strain gauge for the tip deflection and a tachometer for the hub rate,
# read by a data-acquisition loop slower than the simulation publishes, with
# a transport delay. The true state stays on the truth/ topics.
# Why these values: a 1024-line encoder read in quadrature (4 counts a line);
# gauge and tachometer noise of the order of a small analog channel's, with a
# bias each as an uncalibrated offset leaves; a sensor rate below the default
# publish rate so the sample-and-hold shows; a delay of a few control steps.
name: noisy_sensors
beam_file: ../beam_thesis.yaml
drive: velocity
effects:
  flexure: true
seed: 2026
sensors:
  rate: 50.0                                     # Hz
  delay_steps: 3                                 # model steps
  hub_angle: {counts_per_revolution: 4096}
  hub_rate: {noise: 0.004, bias: 0.002}          # rad/s
  tip_deflection: {noise: 1.0e-4, bias: 5.0e-5}  # m
