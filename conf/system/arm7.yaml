# The 7-joint spatial arm of torch_mppi/urdf/arm7.urdf (the Franka Emika Panda's published joint layout),
# kinematic and joint-velocity controlled: state = joint angles, control = joint velocities (qdot = u).
defaults:
  - /schema/system/arm7@_here_
  - _self_
name: arm7
u_max: null   # |joint velocity| <= u_max (rad/s); null: the URDF's velocity limits
home: null    # the start, 7 joint angles; null: the ready pose (0, -0.785, 0, -2.356, 0, 1.571, 0.785)
