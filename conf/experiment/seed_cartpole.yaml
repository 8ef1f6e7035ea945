# @package _global_
# The cart-pole with the seed's sampler settings (K = 1000, N = 100 x 0.01 s, lambda = 250 absolute, noise
# std 10 N, explicit Euler, no bounds, nominal plant) and its quadratic cost with the weights given the same
# roles: 1e3 on the pole angle, 1e-3 on its rate, 10 on the cart position, 0.1 on its velocity, i.e.
# diag(10, 0.1, 1e3, 1e-3) on [x, xdot, theta, thetadot]; starting hanging at rest, 5 s.
#   python -m torch_mppi.run experiment=seed_cartpole
defaults:
  - override /system: cartpole
  - override /cost: quadratic
  - override /sim: nominal

system:
  u_max: 10000.0
cost:
  state: [10.0, 0.1, 1000.0, 0.001]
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
