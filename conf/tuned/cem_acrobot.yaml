# @package _global_
# CEM on the acrobot: a std floor of 1 N m and half-way smoothing (20 of 20 episodes with control noise 1 and
# masses +10%; 13 of 20 with the class defaults, min_std 0.05 and alpha 0.8). Chosen with controller=cem
# system=acrobot.
controller:
  min_std: 1.0
  alpha: 0.5
