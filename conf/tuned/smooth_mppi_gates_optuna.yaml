# @package _global_
# Smooth MPPI on the gates task as tuned by Optuna (python -m torch_mppi.run -m +tune=smooth_mppi_gates: 30 TPE
# trials, 10 episodes each on seed 100; the study and its evaluation on the benchmark's seeds: docs/benchmarks.md).
# The horizon is what mattered: 11 of the 13 trials with 10 knots (0.5 s) and all 8 with 15 flew every episode
# through every gate, at noise gains of 0.05-0.6 and temperatures of 0.01-0.5; of the 9 with 20 knots or more
# (the task's 1 s), one flew 9 of 10 episodes through and the others none.
# The preset brings its task, so that its values come after the task's (a task added with +task= comes after
# every other default and would set its own horizon back): select both with
#   python -m torch_mppi.run controller=smooth_mppi tuned=smooth_mppi_gates_optuna      (no +task=gates)
defaults:
  - /task: gates
  - _self_

noise:
  gain: 0.2711
controller:
  horizon: 10
  lambda_: 0.2834
  rate_cost: 0.000962
