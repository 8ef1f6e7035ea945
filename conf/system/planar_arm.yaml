# The 3-link planar arm of torch_mppi/urdf/planar_arm.urdf (links 0.5, 0.4, 0.3 m), kinematic and
# joint-velocity controlled: state = joint angles, control = joint velocities (qdot = u).
defaults:
  - /schema/system/planar_arm@_here_
  - _self_
name: planar_arm
u_max: null   # |joint velocity| <= u_max (rad/s); null: the URDF's velocity limits (2 rad/s)
home: null    # the start, 3 joint angles; null: (0.5, -0.5, -0.5)
