# @package _global_
# Tune CEM on the acrobot with |tau| <= 10 N m (the benchmark's acrobot10 task) with Optuna's TPE sampler:
#   pip install -e ".[tune]"
#   python -m torch_mppi.run -m +tune=cem_acrobot [hydra.sweeper.n_trials=40]
# Each trial is one batch of 20 episodes on seed 100 (tuning seeds stay below the benchmark's 1000); the
# objective is success first, then the median swing-up time (torch_mppi.metrics.tuning_objective), maximised.
# The study lives in optuna.db in the sweep folder: rerun the same command with
# hydra.sweep.dir=THAT_FOLDER to resume it, or open it with optuna-dashboard sqlite:///THAT_FOLDER/optuna.db.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /system: acrobot
  - override /cost: acrobot_swingup
  - override /controller: cem

system:
  u_max: 10.0
sim:
  duration: 10.0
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
    dir: multirun/tune/cem_acrobot/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    direction: maximize
    study_name: cem_acrobot
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 40
    n_jobs: 1
    sampler:
      seed: 0
    params:  # K stays at its default (1024): the same compute as the preset it is compared with
      noise.std: interval(0.5, 6.0)
      controller.horizon: range(6, 30, step=2)
      controller.dt: choice(0.03, 0.05, 0.08)
      controller.elite_fraction: tag(log, interval(0.01, 0.3))
      controller.alpha: interval(0.2, 1.0)
      controller.min_std: interval(0.1, 3.0)
