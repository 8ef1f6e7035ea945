# @package _global_
# Chosen with system=urdf: the acrobot's (its defaults are the packaged acrobot). The knot noise is in N m: for a
# robot of your own, about the torques its joints need (e.g. noise.std with noise.scale, one factor per joint).
noise:
  std: 3.0
sim:
  duration: 10.0
