# @package _global_
# CEM on the race (the kinematic bicycle round the oval) as tuned by Optuna (python -m torch_mppi.run -m
# +tune=cem_race: 30 TPE trials, 10 episodes each on seed 100; the study and its evaluation on the benchmark's
# seeds: docs/benchmarks.md). About twice the system's knot noise, 35 knots of 0.1 s (the system's 20), few
# elites and slow smoothing. Not chosen by default: select it with tuned=cem_bicycle_optuna.
noise:
  gain: 1.963
controller:
  horizon: 35
  elite_fraction: 0.01483
  alpha: 0.3738
  min_std: 0.02616
