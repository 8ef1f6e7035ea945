# MPPI (torch_mppi.controllers.MPPI). The plan is `horizon` knots `dt` apart, replanned every control_dt.
defaults:
  - /schema/controller/mppi@_here_
  - _self_
name: mppi
