# @package _global_
# Smooth MPPI on the acrobot as tuned by Optuna (python -m torch_mppi.run -m +tune=smooth_mppi_acrobot: 30 TPE
# trials on |tau| <= 20 N m, seed 100; the study and its evaluation on the benchmark's seeds: docs/benchmarks.md).
# Its noise is the change of torque per knot, summed along the horizon: the study's best is 1.2 N m per knot
# (the system's 3) on the default 10 knots, at a lower temperature. Not chosen by default: select it with
# tuned=smooth_mppi_acrobot_optuna.
noise:
  std: 1.2085
controller:
  horizon: 10
  lambda_: 0.044
  rate_cost: 8.575e-06
