# The default cost of system=arm7 (config.yaml picks cost/${system}): reaching a target, arm7_reach.yaml.
defaults:
  - arm7_reach
  - _self_
