# A teaching lab's rotary flexible link: Quanser's Rotary Flexible Link
# (FLEXGAGE module on the SRV02 rotary servo, high-gear configuration),
# driven by its amplifier voltage: a torque drive whose back-EMF acts as a
# viscous hub friction.
#
# Sources (Quanser Inc.'s QUARC courseware scripts for these experiments):
# - config_flexgage_exp.m (Rotary Flexible Link): link length 15 in, link
#   mass 65 g, first natural frequency "experimentally determined to be
#   3 Hz" (the link on a held hub: Quanser's K_Stiff = (2 pi 3)^2 Jl).
# - setup_flexlink_exp.m (Rotary Flexible Link): the SRV02 in the HIGH
#   gear configuration with the E encoder and the tachometer.
# - the SRV02 constants as Quanser's SRV02 setup scripts give them: armature
#   resistance 2.6 ohm, torque and back-EMF constants 0.00767, internal and
#   external gears 14 x 5 = 70 (high gear), gearbox efficiency 0.90, motor
#   efficiency 0.69, rotor inertia 3.9e-7 kg m^2, tachometer 7e-8 kg m^2; a
#   1024-line encoder read in quadrature (4096 counts a revolution), and the
#   1 kHz sample rate of the QUARC models.
#
# Derived here (docs/identify.md gives the arithmetic):
# - the strip: stainless steel assumed (density 7900 kg/m^3, E 193 GPa), so
#   area = mass / (density length); EI from the clamped first frequency,
#   EI = (2 pi 3 Hz / 1.8751^2)^2 (mass / length) length^4 = 0.1033 N m^2;
#   second_moment = EI / E; thickness and height of the rectangle with that
#   area and second moment (0.55 mm by 39.6 mm).
# - hub inertia: the motor reflected through the gears, eta_g Kg^2 Jm
#   (the SRV02's own output-gear inertia is left out: not in the sources).
# - the drive: torque = beta_m V with beta_m = eta_m eta_g kt Kg / Rm =
#   0.1282 N m/V, so a command in N m is 0.1282 x the volts; the back-EMF
#   is beta_m km Kg = 0.0689 N m s/rad of viscous friction at the hub; the
#   torque limit is the +-10 V the amplifier takes.
# - the strain gauge's noise is an assumption (no figure in the sources).
# Starting values for `identify` (docs/identify.md), not a calibration.
name: quanser_rotflex
beam:
  density: 7900.0            # kg/m^3, stainless steel (assumed)
  youngs_modulus: 193.0e9    # Pa, stainless steel (assumed)
  length: 0.381              # m, 15 in (config_flexgage_exp.m)
  area: 2.1595e-5            # m^2, 65 g over 0.381 m of steel
  second_moment: 5.3534e-13  # m^4, EI / E from the 3 Hz first mode
  thickness: 5.454e-4        # m, bending direction
  height: 3.9595e-2          # m
hub:
  inertia: 2.0286e-3         # kg m^2, 0.9 x 70^2 x 4.6e-7
  radius: 0.0                # m, the link length is counted from the axis (Jl = m L^2 / 3)
drive: torque
effects:
  flexure: true
hub_friction:
  viscous: 0.0689            # N m s/rad, the back-EMF of a voltage drive
actuator:
  torque_limit: 1.282        # N m, +-10 V
sensors:
  hub_angle: {counts_per_revolution: 4096}
  tip_deflection: {noise: 2.0e-5, bias: 0.0}   # m (assumed)
