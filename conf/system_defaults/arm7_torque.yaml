# @package _global_
# Chosen with system=arm7_torque (docs/models.md, "A robot from its URDF"): knot noise in N m, lighter on the wrist's
# joints (their inertia about their axes is mostly the drives' armature); a 0.5 s horizon of 25 knots; the command
# compiled one model step at a time (docs/performance.md, "A rigid-body model": 36 s to compile against 227 s for
# chunks of ten steps, whose command is 1.8x faster). MPPI's temperature: tuned/mppi_arm7_torque.yaml.
noise:
  std: 0.7
  scale: [1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.25]
controller:
  num_samples: 1024
  horizon: 25
  dt: 0.02
  integrator: semi_implicit_euler
  compile_chunk: 1
sim:
  duration: 4.0
  dt: 0.02
  control_noise_std: 0.1
