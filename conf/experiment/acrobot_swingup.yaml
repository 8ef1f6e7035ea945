# @package _global_
# The measured acrobot swing-up (why its cost is built so: docs/design.md), every setting spelled out:
#   python -m torch_mppi.run experiment=acrobot_swingup
defaults:
  - override /system: acrobot
  - override /cost: acrobot_swingup
  - override /sim: default

system:
  u_max: 20.0
noise:
  std: 3.0
controller:
  num_samples: 1024
  horizon: 10
  dt: 0.05
  substeps: 1
  interpolation: hold
  integrator: rk4
  lambda_: 0.1
  temperature: relative
  information_cost: false
  keep_nominal: true
  keep_zero: true
sim:
  duration: 10.0
  dt: 0.01
  control_noise_std: 1.0
  mismatch:
    relative: 0.1
    mode: fixed
