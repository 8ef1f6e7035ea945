# @package _global_
# Tune predictive sampling on the acrobot with |tau| <= 20 N m (the benchmark's acrobot20 task) with Optuna's
# TPE sampler:
#   pip install -e ".[tune]"
#   python -m torch_mppi.run -m +tune=predictive_sampling_acrobot threads=1 [hydra.sweeper.n_trials=40]
# Each trial is one batch of 20 episodes on seed 100 (tuning seeds stay below the benchmark's 1000); the
# objective is success by the balanced rule first, then the median swing-up time
# (torch_mppi.metrics.tuning_objective), maximised. Predictive sampling keeps the best sample, so the noise's
# size and the knots' interpolation are what shape its plan.
defaults:
  - /task: acrobot20
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /controller: predictive_sampling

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
    dir: multirun/tune/predictive_sampling_acrobot/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    direction: maximize
    study_name: predictive_sampling_acrobot
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 40
    n_jobs: 1
    sampler:
      seed: 0
    params:  # K stays at its default (1024): the same compute as the other controllers' row
      noise.std: tag(log, interval(0.2, 6.0))
      controller.horizon: range(6, 30, step=2)
      controller.dt: choice(0.03, 0.05, 0.08)
      controller.interpolation: choice(hold, linear, cubic)
