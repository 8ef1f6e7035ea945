# @package _global_
# Success against the plant's parameter mismatch: every mass (and its inertia) 0-50% off, either the same
# factor for every episode (fixed) or drawn per episode in [1 - r, 1 + r] (uniform); control noise std 1.
#   python -m torch_mppi.run -m +benchmark=robustness
# The control-noise curve is its own sweep: +benchmark=robustness_noise.
controller:
  compile: true
sim:
  episodes: 20
  seed: 1000
  control_noise_std: 1.0
recording:
  enabled: false
progress: false

hydra:
  sweep:
    dir: multirun/benchmark/robustness/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,predictive_sampling,cem
      +task: cartpole,acrobot20
      sim.mismatch.relative: 0.0,0.1,0.2,0.3,0.5
      sim.mismatch.mode: fixed,uniform
