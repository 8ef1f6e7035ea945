# The closed loop steps MuJoCo's model of the same system, with the same perturbations (sim.mismatch sets MuJoCo's
# masses; the control noise is added as with plant=model): the cart-pole, the acrobot, the two-link arm, or a
# URDF's rigid-body system (arm7_torque). Needs the mujoco package (pip install "torch_mppi[mujoco]").
#   python -m torch_mppi.run system=acrobot plant=mujoco
defaults:
  - /schema/plant/plant@_here_
  - _self_
name: mujoco
timestep: 0.001     # s, MuJoCo's step: sim.dt / sim.substeps must be a whole number of them
integrator: RK4     # RK4 | Euler | implicitfast
