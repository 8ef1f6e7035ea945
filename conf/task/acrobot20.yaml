# @package _global_
# Task: acrobot (elbow only) swing-up, |tau| <= 20 N m, 10 s.
#   python -m torch_mppi.run +task=acrobot20
defaults:
  - override /system: acrobot
  - override /cost: acrobot_swingup

system:
  u_max: 20.0
sim:
  duration: 10.0
