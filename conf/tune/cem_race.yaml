# @package _global_
# Tune CEM on the race (the kinematic bicycle round the 194 m oval) with Optuna's TPE sampler:
#   pip install -e ".[tune]"
#   python -m torch_mppi.run -m +tune=cem_race threads=1 [hydra.sweeper.n_trials=30]
# Each trial is one batch of 10 episodes on seed 100 (tuning seeds stay below the benchmark's 1000); the
# objective is success (a lap without leaving the track) first, then the median lap time
# (torch_mppi.metrics.tuning_objective), maximised. noise.gain scales the bicycle's per-control noise as a
# whole (acceleration and steering keep their ratio).
defaults:
  - /task: race
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /controller: cem

sim:
  episodes: 10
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
    dir: multirun/tune/cem_race/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    direction: maximize
    study_name: cem_race
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 30
    n_jobs: 1
    sampler:
      seed: 0
    params:  # K stays at the task's 1024
      noise.gain: tag(log, interval(0.1, 3.0))
      controller.elite_fraction: tag(log, interval(0.01, 0.3))
      controller.alpha: interval(0.2, 1.0)
      controller.min_std: tag(log, interval(0.01, 1.0))
      controller.horizon: range(10, 40, step=5)
