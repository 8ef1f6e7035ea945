# @package _global_
# CEM on the acrobot as tuned by Optuna (python -m torch_mppi.run -m +tune=cem_acrobot: 40 TPE trials on
# |tau| <= 10 N m, seed 100; the study and its evaluation on the benchmark's seeds: docs/benchmarks.md).
# Not chosen by default: select it with tuned=cem_acrobot_optuna (it replaces conf/tuned/cem_acrobot.yaml).
noise:
  std: 3.95
controller:
  horizon: 18
  dt: 0.03
  elite_fraction: 0.017
  alpha: 0.85
  min_std: 2.05
