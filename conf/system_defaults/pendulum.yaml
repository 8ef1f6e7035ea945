# @package _global_
# Chosen with system=pendulum (not tuned).
noise:
  std: 2.0
sim:
  duration: 5.0
