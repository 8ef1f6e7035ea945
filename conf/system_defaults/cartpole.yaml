# @package _global_
# Chosen with system=cartpole.
noise:
  std: 20.0
sim:
  duration: 5.0
