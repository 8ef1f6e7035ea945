# @package _global_
# Task: acrobot (elbow only) swing-up with half the torque, |tau| <= 10 N m, 10 s.
#   python -m torch_mppi.run +task=acrobot10
defaults:
  - override /system: acrobot
  - override /cost: acrobot_swingup

system:
  u_max: 10.0
sim:
  duration: 10.0
