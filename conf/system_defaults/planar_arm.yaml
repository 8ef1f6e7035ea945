# @package _global_
# Chosen with system=planar_arm (measured: reaches the default target in about 1 s, seeds 0-2).
noise:
  std: 0.5          # rad/s per knot (1.0 hovered at the tolerance with some noise streams)
controller:
  num_samples: 256
sim:
  duration: 3.0
  dt: 0.02
  control_noise_std: 0.05
