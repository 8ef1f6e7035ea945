# The plant is the model: no control noise, no parameter mismatch, no process noise.
defaults:
  - /schema/sim/sim@_here_
  - _self_
control_noise_std: 0.0
mismatch:
  relative: 0.0
