# @package _global_
# Predictive sampling on the acrobot as tuned by Optuna (python -m torch_mppi.run -m +tune=predictive_sampling_acrobot:
# 40 TPE trials on |tau| <= 20 N m, seed 100; the study and its evaluation on the benchmark's seeds:
# docs/benchmarks.md). A small knot noise (0.49 N m against the system's 3) on 16 knots of 0.03 s: the best of
# K small changes refines the plan instead of replacing it. Not chosen by default: select it with
# tuned=predictive_sampling_acrobot_optuna.
noise:
  std: 0.4892
controller:
  horizon: 16
  dt: 0.03
  interpolation: hold
