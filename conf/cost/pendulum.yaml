# The default cost of system=pendulum (config.yaml picks cost/${system}): the swing-up, pendulum_swingup.yaml.
defaults:
  - pendulum_swingup
  - _self_
