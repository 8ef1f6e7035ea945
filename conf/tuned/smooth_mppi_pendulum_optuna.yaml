# @package _global_
# Smooth MPPI on the pendulum as tuned by Optuna (python -m torch_mppi.run -m +tune=smooth_mppi_pendulum: 30 TPE
# trials on |tau| <= 5 N m, seed 100; the study and its evaluation on the benchmark's seeds: docs/benchmarks.md).
# Its noise is the change of torque per knot, summed along the horizon: the system's 2 N m per knot reaches
# 2 sqrt(10) = 6.3 N m at the tenth knot, past the bound; the study's best is 0.28 N m. Not chosen by default:
# select it with tuned=smooth_mppi_pendulum_optuna.
noise:
  std: 0.2797
controller:
  horizon: 10
  lambda_: 0.0137
  rate_cost: 1.245e-05
