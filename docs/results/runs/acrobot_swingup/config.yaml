system:
  name: acrobot
  u_max: 20.0
  u_min: null
  m1: 1.0
  m2: 1.0
  l1: 1.0
  l2: 1.0
  lc1: 0.5
  lc2: 0.5
  I1: 0.3333333333333333
  I2: 0.3333333333333333
  g: 9.81
cost:
  name: swingup
  energy: 1.0
  tip: 0.2
  control: 0.001
  lqr_q: null
  lqr_r: 1.0
  cap: 100.0
  state: null
noise:
  name: gaussian
  std: 3.0
  sigma: null
  factor: null
controller:
  name: mppi
  num_samples: 1024
  horizon: 10
  dt: 0.05
  control_dt: 0.01
  substeps: 1
  interpolation: hold
  integrator: rk4
  lambda_: 0.1
  temperature: relative
  information_cost: false
  keep_nominal: true
  keep_zero: true
  noise_channel: control
  u_min: null
  u_max: null
  u_init: 0.0
  seed: 0
sim:
  duration: 10.0
  dt: 0.01
  control_noise_std: 1.0
  process_noise_std: 0.0
  substeps: 1
  seed: 0
  initial_state: null
  episodes: 1
  initial_state_std: 0.0
  mismatch:
    relative: 0.1
    mode: fixed
    names: null
device: cpu
dtype: float32
threads: 1
progress: false
recording:
  enabled: true
  best: 32
  random: 8
  max_points: 8
  trail_steps: 300
  plan: mean
  send_every: 25
