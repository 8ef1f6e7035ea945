# @package _global_
# Task: two-link arm (both joints actuated) swing-up, |tau_1|, |tau_2| <= 20 N m, 10 s.
#   python -m torch_mppi.run +task=two_link_arm
defaults:
  - override /system: two_link_arm
  - override /cost: two_link_arm_swingup

system:
  u_max: 20.0
sim:
  duration: 10.0
