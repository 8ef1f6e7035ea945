# The fully actuated planar two-link arm (acrobot with B = I). Parameters as the acrobot's.
defaults:
  - /schema/system/two_link_arm@_here_
  - _self_
name: two_link_arm
u_max: 20.0   # |tau_shoulder|, |tau_elbow| <= u_max (N m)
