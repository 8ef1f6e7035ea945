# MPPI (torch_mppi.controllers.MPPI). Every key and its default comes from the class's signature; the plan is
# `horizon` knots `dt` apart, shifted by sim.dt after each command.
defaults:
  - /schema/controller/mppi@_here_
  - _self_
name: mppi
