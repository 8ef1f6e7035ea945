# The default cost of system=urdf (config.yaml picks cost/${system}): the swing-up to system.upright,
# urdf_swingup.yaml. For an arm that reaches a point, a reach cost instead: cost=arm7_torque_reach cost.target=[x,y,z].
defaults:
  - urdf_swingup
  - _self_
