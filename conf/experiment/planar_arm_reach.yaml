# @package _global_
# The planar arm reaching a target, every setting spelled out:
#   python -m torch_mppi.run experiment=planar_arm_reach [cost.target=[0.2,-0.9]]
defaults:
  - override /system: planar_arm
  - override /cost: planar_arm_reach
  - override /sim: default

cost:
  target: [0.3, 0.8]
  terminal: 10.0
  control: 0.01
  limits: 100.0
  tolerance: 0.03
noise:
  std: 1.0
controller:
  num_samples: 256
  horizon: 10
  dt: 0.05
  lambda_: 0.1
  temperature: relative
  information_cost: false
sim:
  duration: 3.0
  dt: 0.02
  control_noise_std: 0.05
