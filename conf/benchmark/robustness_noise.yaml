# @package _global_
# Success against the std of the noise added to the applied control (N or N m); masses +10% (fixed).
#   python -m torch_mppi.run -m +benchmark=robustness_noise
controller:
  compile: true
sim:
  episodes: 20
  seed: 1000
  mismatch:
    relative: 0.1
    mode: fixed
recording:
  enabled: false
progress: false

hydra:
  sweep:
    dir: multirun/benchmark/robustness_noise/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,predictive_sampling,cem
      +task: cartpole,acrobot20
      sim.control_noise_std: 0.0,1.0,2.0,5.0
