# @package _global_
# Tune smooth MPPI on the acrobot with |tau| <= 20 N m (the benchmark's acrobot20 task) with Optuna's TPE sampler:
#   pip install -e ".[tune]"
#   python -m torch_mppi.run -m +tune=smooth_mppi_acrobot threads=1 [hydra.sweeper.n_trials=30]
# Each trial is one batch of 20 episodes on seed 100 (tuning seeds stay below the benchmark's 1000); the
# objective is success by the balanced rule first, then the median swing-up time
# (torch_mppi.metrics.tuning_objective), maximised. Smooth MPPI's noise is the change of the elbow's torque per
# knot and its action-rate cost weighs the rates it ran.
defaults:
  - /task: acrobot20
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /controller: smooth_mppi

sim:
  episodes: 20
  seed: 100
controller:
  compile: true
recording:
  enabled: false
progress: false
objective: success

hydra:
  callbacks:
    sweep_folder:  # the folder exists before the study is created in it
      _target_: torch_mppi.callbacks.SweepFolder
  sweep:
    dir: multirun/tune/smooth_mppi_acrobot/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    direction: maximize
    study_name: smooth_mppi_acrobot
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 30
    n_jobs: 1
    sampler:
      seed: 0
    params:  # K stays at its default (1024)
      noise.std: tag(log, interval(0.1, 4.0))
      controller.lambda_: tag(log, interval(0.01, 1.0))
      controller.horizon: range(6, 30, step=2)
      controller.rate_cost: tag(log, interval(0.000001, 0.01))
