# The thesis arm on a realistic lab drive: a small DC servo motor behind a
# spur gearhead, run as a velocity servo (the usual amplifier mode on lab
# flexible-arm rigs), with the friction and torque limit such a drive has.
# Why these values (what they stand for, not a datasheet to go stale):
# - torque_limit: a small servo's peak torque at the gearhead output; set so
#   that it clips the steps of a velocity pulse (an ideal drive answers them
#   with one-step torque impulses) but not the torque of the cruise between
#   them (docs/arm_effects.md shows both).
# - bandwidth: a PWM amplifier's current loop is some hundreds of Hz, far
#   above the velocity loop it serves.
# - velocity_loop: tuned a few times above the beam's first mode, as a drive
#   tuned on the rigid load would be; well below the current loop.
# - hub_friction: a spur gearhead's Coulomb friction is a few percent of the
#   drive's peak torque, its breakaway (stiction) about half as much again,
#   and the viscous term is the motor's back-EMF and bearing drag reflected
#   through the gear ratio squared.
name: lab_motor
beam_file: ../beam_thesis.yaml
drive: velocity
effects:
  flexure: true
actuator:
  torque_limit: 0.15      # N m at the hub
  bandwidth: 400.0        # Hz
  velocity_loop:
    bandwidth: 6.0        # Hz
    damping: 0.9
hub_friction:
  coulomb: 0.006          # N m
  breakaway: 0.009        # N m
  viscous: 0.004          # N m s/rad
