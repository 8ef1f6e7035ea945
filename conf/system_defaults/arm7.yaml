# @package _global_
# Chosen with system=arm7 (measured: reaches the default target in about 1 s).
noise:
  std: 1.0          # rad/s per knot
controller:
  num_samples: 256
sim:
  duration: 3.0
  dt: 0.02
  control_noise_std: 0.05
