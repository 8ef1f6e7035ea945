# swingup_cost plus a quadratic on the wrapped error to the upright that keeps the cart near x = 0.
defaults:
  - /schema/cost/swingup@_here_
  - _self_
name: swingup
state: [1.0, 0.0, 0.0, 0.0]
