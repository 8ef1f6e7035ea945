# The closed loop against a perturbed plant (seed eq. 3.1): noise on the applied control, heavier masses.
defaults:
  - /schema/sim/sim@_here_
  - _self_
