# The default cost of system=two_link_arm (config.yaml picks cost/${system}): the swing-up, two_link_arm_swingup.yaml.
defaults:
  - two_link_arm_swingup
  - _self_
