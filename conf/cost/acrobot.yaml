# The default cost of system=acrobot (config.yaml picks cost/${system}): the swing-up, acrobot_swingup.yaml.
defaults:
  - acrobot_swingup
  - _self_
