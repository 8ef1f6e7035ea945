# The default cost of system=planar_arm (config.yaml picks cost/${system}): reaching a target, planar_arm_reach.yaml.
defaults:
  - planar_arm_reach
  - _self_
