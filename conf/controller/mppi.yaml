# MPPI (torch_mppi.controllers.MPPI). The plan is `horizon` knots `dt` apart, replanned every control_dt.
defaults:
  - schema_mppi
  - _self_
name: mppi
