# swingup_cost (torch_mppi.costs): energy error + tip distance + control, terminal energy + capped LQR value.
defaults:
  - /schema/cost/swingup@_here_
  - _self_
name: swingup
