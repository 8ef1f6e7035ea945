# @package _global_
# Cart-pole swing-up: python -m torch_mppi.run experiment=cartpole_swingup
defaults:
  - override /system: cartpole
  - override /cost: cartpole_swingup
  - override /sim: default

system:
  u_max: 50.0
noise:
  std: 20.0
controller:
  num_samples: 1024
  horizon: 10
  dt: 0.05
  lambda_: 0.1
  temperature: relative
  information_cost: false
sim:
  duration: 5.0
  dt: 0.01
  control_noise_std: 1.0
  mismatch:
    relative: 0.1
    mode: fixed
