# Fitted by `identify` to /tmp/idf/quanser/rotflex_fit.mcap
# from the start scene /work/wt/identify/config/scenes/quanser_rotflex.yaml; the report: rotflex_fitted.md.
#
# youngs_modulus: 1.69828e+11 Pa (95 % 1.69693e+11 to 1.69963e+11)
# density: 8689.26 kg/m^3 (95 % 8680.89 to 8697.64)
# hub_inertia: 0.00243447 kg m^2 (95 % 0.00243099 to 0.00243797)
# friction_viscous: 0.0585711 N m s/rad (95 % 0.0585139 to 0.0586283)
# tip_bias: 2.72639e-05 m (95 % 2.31633e-05 to 3.13645e-05)
# rate_bias: -2.6143e-08 rad/s (95 % -0.0005021 to 0.000502047)
# angle_offset: -0.000759953 rad (95 % -0.000860013 to -0.000659893)
name: quanser_rotflex
beam:
  density: 8689.261238702264
  youngs_modulus: 169827947290.99762
  length: 0.381
  area: 2.1595e-05
  second_moment: 5.3534e-13
  thickness: 0.0005454
  height: 0.039595
hub:
  inertia: 0.002434472813530875
  radius: 0.0
drive: torque
effects:
  flexure: true
hub_friction:
  viscous: 0.05857105245761959
  coulomb: 0.0
  breakaway: 0.0
actuator:
  torque_limit: 1.282
sensors:
  hub_angle:
    counts_per_revolution: 4096
  hub_rate:
    noise: 2.1722282377158927e-05
    bias: -2.6142953497328817e-08
  tip_deflection:
    noise: 1.955353538553136e-05
    bias: 2.7263929480157615e-05
seed: 0
