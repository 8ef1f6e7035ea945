# reach_cost of the 7-joint arm: the target is a world point (x, y, z), z up (the base at the origin).
defaults:
  - /schema/cost/reach@_here_
  - _self_
name: reach
target: [0.45, 0.25, 0.45]
