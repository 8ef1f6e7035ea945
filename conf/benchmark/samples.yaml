# @package _global_
# Success against the number of samples K, per controller and task (and the smallest K that reaches 95%).
#   python -m torch_mppi.run -m +benchmark=samples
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
    dir: multirun/benchmark/samples/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,predictive_sampling,cem
      +task: cartpole,acrobot20
      controller.num_samples: 32,64,128,256,512,1024,2048,4096
