# @package _global_
# The same closed loops against two plants: the system's own equations (plant=model, RK4 at the control period)
# and MuJoCo's model of the same system (plant=mujoco, RK4 at 1 ms), with the same perturbations (each task's
# mismatch and control noise); every controller, 20 episodes each (one batch), compiled. Needs mujoco.
#   python -m torch_mppi.run -m +benchmark=plants threads=1
#   python -m torch_mppi.report multirun/benchmark/plants/DATE_TIME      # -> benchmark.md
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
    dir: multirun/benchmark/plants/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller: mppi,predictive_sampling,cem,smooth_mppi,log_mppi,tsallis_mppi
      +task: cartpole,acrobot20,two_link_arm,arm7_reach_obstacle
      plant: model,mujoco
