# swingup_cost (torch_mppi.costs) of a robot from its URDF (system=urdf), to its system.upright pose: energy error +
# tip distance (the end link's) + control, terminal energy + capped LQR value, as the acrobot's.
defaults:
  - /schema/cost/swingup@_here_
  - _self_
name: swingup
