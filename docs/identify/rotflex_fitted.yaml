# Fitted by `identify` to docs/identify/rotflex_fit.mcap
# from the start scene /work/wt/identify/config/scenes/quanser_rotflex.yaml; the report: rotflex_fitted.md.
#
# youngs_modulus: 1.6984e+11 Pa (99 % 1.69773e+11 to 1.69906e+11)
# density: 8689.98 kg/m^3 (99 % 8686.43 to 8693.52)
# hub_inertia: 0.00243432 kg m^2 (99 % 0.00243297 to 0.00243567)
# friction_viscous: 0.0585651 N m s/rad (99 % 0.0585449 to 0.0585854)
# tip_bias: 2.72635e-05 m (99 % 2.39795e-05 to 3.05474e-05)
# rate_bias: -3.72925e-10 rad/s (99 % -5.188e-05 to 5.18793e-05)
# angle_offset: -0.000760728 rad (99 % -0.000892084 to -0.000629372)
name: quanser_rotflex
beam:
  density: 8689.975913661472
  youngs_modulus: 169839564574.9248
  length: 0.381
  area: 2.1595e-05
  second_moment: 5.3534e-13
  thickness: 0.0005454
  height: 0.039595
hub:
  inertia: 0.002434320920255702
  radius: 0.0
drive: torque
effects:
  flexure: true
hub_friction:
  viscous: 0.058565118372693355
  coulomb: 0.0
  breakaway: 0.0
actuator:
  torque_limit: 1.282
sensors:
  hub_angle:
    counts_per_revolution: 4096
  hub_rate:
    noise: 4.911539659428969e-07
    bias: -3.729253660054868e-10
  tip_deflection:
    noise: 1.9617550421974826e-05
    bias: 2.7263452251646312e-05
seed: 0
