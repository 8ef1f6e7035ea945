# @package _global_
# The headline table: every controller x every task at its preset, 20 episodes each (one batch), compiled.
#   python -m torch_mppi.run -m +benchmark=swingup [hydra/launcher=joblib]
#   python -m torch_mppi.report multirun/benchmark/swingup/DATE_TIME      # -> benchmark.md
# Evaluation seed 1000 (tuning uses seeds below 1000): docs/benchmarks.md.
controller:
  compile: true
sim:
  episodes: 20
  seed: 1000
recording:
  enabled: false
progress: false

hydra:
  sweep:
    dir: multirun/benchmark/swingup/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,predictive_sampling,cem,smooth_mppi,log_mppi,tsallis_mppi
      +task: cartpole,acrobot20,acrobot10,two_link_arm,pendulum
