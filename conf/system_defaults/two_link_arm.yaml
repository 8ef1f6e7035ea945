# @package _global_
# Chosen with system=two_link_arm (not tuned).
noise:
  std: 3.0
sim:
  duration: 10.0
