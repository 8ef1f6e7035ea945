# A cost of one's own plain functions (torch_mppi.costs.FunctionCost), named by their import paths: running q(x, u)
# and terminal phi(x), on tensors with leading batch dimensions (x (..., nx), u (..., nu) -> (...)). The module must
# be importable where the app runs (installed, or on PYTHONPATH); each is called once at the start state first.
#   PYTHONPATH=. python -m torch_mppi.run system=pendulum cost=function cost.running=my_costs.upright
defaults:
  - /schema/cost/function@_here_
  - _self_
name: function
running: null    # package.module.function: q(x, u) -> (...)
terminal: null   # package.module.function: phi(x) -> (...), or null
