# @package _global_
# A quick end-to-end check of the benchmark pipeline: two controllers x two tasks, 4 episodes of 4 s, eager.
# Four seconds are enough for the cart-pole and the pendulum to swing up and hold for the last second.
#   python -m torch_mppi.run -m +benchmark=smoke && python -m torch_mppi.report multirun/benchmark/smoke/...
controller:
  compile: false
  num_samples: 256
sim:
  episodes: 4
  seed: 1000
  duration: 4.0
recording:
  enabled: false
progress: false

hydra:
  sweep:
    dir: multirun/benchmark/smoke/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,cem
      +task: cartpole,pendulum
