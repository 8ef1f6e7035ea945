# @package _global_
# Chosen with system=acrobot (measured: 10 of 10 episodes swing up, median about 3.5 s).
noise:
  std: 3.0
sim:
  duration: 10.0
