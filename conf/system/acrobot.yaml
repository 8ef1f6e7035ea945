# The elbow-only acrobot (seed eq. 3.3). Physical parameters default to the seed's (torch_mppi.systems.Acrobot);
# override any of m1, m2, l1, l2, lc1, lc2, I1, I2, g here or on the command line.
defaults:
  - /schema/system/acrobot@_here_
  - _self_
name: acrobot
u_max: 20.0   # |tau_elbow| <= u_max (N m); u_min defaults to -u_max
