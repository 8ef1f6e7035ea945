# @package _global_
# The seed's MATLAB code (Mini-Project/MAIN.m of the repository its section 4 names), read in our conventions:
#   K = 1000 samples, N = 100 steps of dt = 0.01 s, 500 iterations (5 s), lambda = 250 (absolute), explicit
#   Euler, control noise 10 * randn with ONE scalar sample added to both joint torques (noise.factor), the
#   state cost (x - x_goal)^T diag(1e3, 1e-3, 10, 0.1) (x - x_goal) dt on [q1, q1dot, q2, q2dot] with the
#   plain difference (no angle wrapping), no control cost, no bounds, the plant integrated without noise.
#   Its q1 is measured from the horizontal (q1 = 0 points right, pi/2 up); ours from the downward vertical,
#   so ours = its + pi/2: its start [0 0 0 0] (horizontal, pointing right) is our [pi/2, 0, 0, 0], its goal
#   [pi/2 0 0 0] our upright [pi, 0, 0, 0]. q2 (relative) and the velocities are the same in both.
#   python -m torch_mppi.run experiment=seed_two_link_arm
defaults:
  - override /system: two_link_arm
  - override /cost: quadratic
  - override /sim: nominal

system:
  u_max: 10000.0         # the MATLAB code has no bounds
cost:
  state: [1000.0, 0.001, 10.0, 0.1]
  control: 0.0
  terminal: null
  wrap: false
noise:
  std: null
  factor: [[10.0], [10.0]]  # the same N(0, 10^2) sample on both joints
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
