# Fitted by `identify` to docs/identify/rotflex_fit.mcap
# from the start scene /work/wt/identify/config/scenes/quanser_rotflex.yaml; the report: rotflex_fitted.md.
#
# youngs_modulus: 1.6984e+11 Pa (95 % 1.69793e+11 to 1.69886e+11)
# density: 8689.98 kg/m^3 (95 % 8687.47 to 8692.48)
# hub_inertia: 0.00243432 kg m^2 (95 % 0.00243334 to 0.00243531)
# friction_viscous: 0.0585651 N m s/rad (95 % 0.0585497 to 0.0585805)
# tip_bias: 2.72635e-05 m (95 % 2.47646e-05 to 2.97623e-05)
# rate_bias: -3.72925e-10 rad/s (95 % -3.9476e-05 to 3.94753e-05)
# angle_offset: -0.000760728 rad (95 % -0.000860678 to -0.000660779)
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
