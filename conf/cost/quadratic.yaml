# A plain quadratic: e^T diag(state) e + control |u|^2 running, e^T diag(terminal) e terminal, e the wrapped
# error to the upright. state: null gives 10 on positions and angles, 1 on velocities. Not a swing-up cost.
defaults:
  - /schema/cost/quadratic@_here_
  - _self_
name: quadratic
