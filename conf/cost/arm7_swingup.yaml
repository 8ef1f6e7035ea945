# The default cost of system=arm7: config.yaml picks `${system}_swingup`; an arm has no swing-up, so this slot
# is the reaching cost of arm7_reach.yaml.
defaults:
  - arm7_reach
  - _self_
name: reach
