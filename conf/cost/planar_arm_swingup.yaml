# The default cost of system=planar_arm: config.yaml picks `${system}_swingup`; an arm has no swing-up, so this
# slot is the reaching cost of planar_arm_reach.yaml.
defaults:
  - planar_arm_reach
  - _self_
name: reach
