# @package _global_
# Task: pendulum swing-up, |tau| <= 5 N m (about half the torque that holds it horizontal), 5 s.
#   python -m torch_mppi.run +task=pendulum
defaults:
  - override /system: pendulum
  - override /cost: pendulum_swingup

system:
  u_max: 5.0
sim:
  duration: 5.0
