# @package _global_
# CEM on the cart-pole: a std floor of 4 N and half-way smoothing keep it exploring (20 of 20 episodes with
# control noise 1 and masses +10%; with the class defaults, min_std 0.05 and alpha 0.8, its std collapses
# within a few commands and 0 of 20 swing up). Chosen with controller=cem system=cartpole.
controller:
  min_std: 4.0
  alpha: 0.5
