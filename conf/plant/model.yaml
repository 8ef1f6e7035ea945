# The closed loop steps the system's own equations (with sim.mismatch), RK4 at sim.dt / sim.substeps (the default).
defaults:
  - /schema/plant/plant@_here_
  - _self_
name: model
