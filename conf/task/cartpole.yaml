# @package _global_
# Task: cart-pole swing-up, |F| <= 50 N, 5 s, hanging at rest (benchmark suites: docs/benchmarks.md).
#   python -m torch_mppi.run +task=cartpole
defaults:
  - override /system: cartpole
  - override /cost: cartpole_swingup

system:
  u_max: 50.0
sim:
  duration: 5.0
