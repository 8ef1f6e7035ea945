# @package _global_
# Tune smooth MPPI on the gates task (the quadrotor through four ring gates) with Optuna's TPE sampler:
#   pip install -e ".[tune]"
#   python -m torch_mppi.run -m +tune=smooth_mppi_gates threads=1 [hydra.sweeper.n_trials=30]
# Each trial is one batch of 10 episodes on seed 100 (tuning seeds stay below the benchmark's 1000); the
# objective is the success rate first, then the median finish time (torch_mppi.metrics.tuning_objective).
# noise.gain scales the task's noise matrix as a whole (its rotor-common part with it); smooth MPPI's noise is
# the change of thrust per knot, summed along the horizon.
defaults:
  - /task: gates
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /controller: smooth_mppi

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
    dir: multirun/tune/smooth_mppi_gates/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    direction: maximize
    study_name: smooth_mppi_gates
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 30
    n_jobs: 1
    sampler:
      seed: 0
    params:  # K stays at the task's 1024
      noise.gain: tag(log, interval(0.05, 1.0))
      controller.lambda_: tag(log, interval(0.01, 1.0))
      controller.horizon: range(10, 30, step=5)
      controller.rate_cost: tag(log, interval(0.00001, 0.1))
