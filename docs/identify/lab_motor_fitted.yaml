# Fitted by `identify` to docs/identify/lab_motor_fit.mcap
# from the start scene /work/wt/fit/config/scenes/lab_motor.yaml; the report: lab_motor_fitted.md.
#
# youngs_modulus: 8.52001e+10 Pa (99 % 8.51806e+10 to 8.52195e+10)
# density: 2303.5 kg/m^3 (99 % 2303.01 to 2303.99)
# hub_inertia: 0.00220349 kg m^2 (99 % 0.00219802 to 0.00220898)
# friction_viscous: 0.00319988 N m s/rad (99 % 0.00316144 to 0.00323879)
# friction_coulomb: 0.00690002 N m (99 % 0.00689441 to 0.00690565)
# tip_bias: 8.00444e-05 m (99 % 5.72756e-05 to 0.000102813)
# rate_bias: 0.00258898 rad/s (99 % 0.00165403 to 0.00352392)
# angle_offset: -0.000866577 rad (99 % -0.00106499 to -0.000668164)
name: lab_motor
beam:
  density: 2303.5016883342887
  youngs_modulus: 85200072730.67047
  length: 0.762
  area: 1.613e-05
  second_moment: 9.6361e-13
  thickness: 0.0008467
  height: 0.01905
hub:
  inertia: 0.0022034925545783013
  radius: 0.09525
drive: velocity
effects:
  flexure: true
hub_friction:
  viscous: 0.003199879266641294
  coulomb: 0.006900023586277429
  breakaway: 0.010350035379416143
actuator:
  torque_limit: 0.15
  velocity_loop:
    bandwidth: 6.0
    damping: 0.9
sensors:
  rate: 50.0
  delay_steps: 3
  hub_angle:
    counts_per_revolution: 4096
  hub_rate:
    noise: 0.0036662355279995854
    bias: 0.0025889785899960737
  tip_deflection:
    noise: 9.134733075480972e-05
    bias: 8.004443456716247e-05
seed: 5
