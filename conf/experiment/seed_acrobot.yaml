# @package _global_
# The seed's report text read literally: only the elbow is actuated (B = [0, 1]^T), with the sampler and the
# cost of its MATLAB code (see seed_two_link_arm.yaml: K = 1000, N = 100 x 0.01 s, lambda = 250, noise std 10,
# diag(1e3, 1e-3, 10, 0.1), explicit Euler), starting horizontal, pointing right.
#   python -m torch_mppi.run experiment=seed_acrobot
defaults:
  - override /system: acrobot
  - override /cost: quadratic
  - override /sim: nominal

system:
  u_max: 10000.0
cost:
  state: [1000.0, 0.001, 10.0, 0.1]
  control: 0.0
  terminal: null
  wrap: false
noise:
  std: 10.0
controller:
  num_samples: 1000
  horizon: 100
  dt: 0.01
  substeps: 1
  interpolation: hold
  integrator: euler
  lambda_: 250.0
  temperature: absolute
  information_cost: false
  keep_nominal: false
  keep_zero: false
  u_init: 0.0
sim:
  duration: 5.0
  dt: 0.01
  initial_state: [1.5707963267948966, 0.0, 0.0, 0.0]
