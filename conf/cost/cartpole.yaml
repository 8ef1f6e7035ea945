# The default cost of system=cartpole (config.yaml picks cost/${system}): the swing-up, cartpole_swingup.yaml.
defaults:
  - cartpole_swingup
  - _self_
