# @package _global_
# Success over a lambda x sampling-noise-std grid on the acrobot (|tau| <= 20 N m) for MPPI and log-MPPI.
#   python -m torch_mppi.run -m +benchmark=sensitivity
# The grid is in the acrobot's units (noise std in N m; the temperature is relative, lambda * (median S - min S)).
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
    dir: multirun/benchmark/sensitivity/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,log_mppi
      +task: acrobot20
      controller.lambda_: 0.01,0.03,0.1,0.3,1.0
      noise.std: 1.0,2.0,3.0,5.0,8.0
