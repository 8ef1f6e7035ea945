# The simple pendulum. Parameters m, l, g, b (viscous friction, may be 0).
defaults:
  - /schema/system/pendulum@_here_
  - _self_
name: pendulum
u_max: 5.0   # |tau| <= u_max (N m)
