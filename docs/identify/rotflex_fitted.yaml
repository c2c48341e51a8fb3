# Fitted by `identify` to docs/identify/rotflex_fit.mcap
# from the start scene /work/wt/fit/config/scenes/quanser_rotflex.yaml; the report: rotflex_fitted.md.
#
# youngs_modulus: 1.6984e+11 Pa (99 % 1.69793e+11 to 1.69887e+11)
# density: 8689.99 kg/m^3 (99 % 8687.5 to 8692.48)
# hub_inertia: 0.00243432 kg m^2 (99 % 0.0024335 to 0.00243515)
# friction_viscous: 0.058565 N m s/rad (99 % 0.0585519 to 0.0585781)
# tip_bias: 2.72634e-05 m (99 % 2.39807e-05 to 3.05462e-05)
# rate_bias: -1.10558e-10 rad/s (99 % -2.82331e-05 to 2.82329e-05)
# angle_offset: -0.000760739 rad (99 % -0.000892074 to -0.000629404)
name: quanser_rotflex
beam:
  density: 8689.99280411675
  youngs_modulus: 169839869842.71027
  length: 0.381
  area: 2.1595e-05
  second_moment: 5.3534e-13
  thickness: 0.0005454
  height: 0.039595
hub:
  inertia: 0.002434320270948319
  radius: 0.0
drive: torque
effects:
  flexure: true
hub_friction:
  viscous: 0.05856503523222121
  coulomb: 0.0
  breakaway: 0.0
actuator:
  torque_limit: 1.282
sensors:
  hub_angle:
    counts_per_revolution: 4096
  hub_rate:
    noise: 1.465026247127347e-07
    bias: -1.1055792245304573e-10
  tip_deflection:
    noise: 1.9618871993081926e-05
    bias: 2.7263448378577427e-05
seed: 0
