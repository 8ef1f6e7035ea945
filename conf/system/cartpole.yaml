# The cart-pole (seed eq. 3.2). Parameters m1 (cart), m2 (pole mass), l, g default to the seed's.
defaults:
  - /schema/system/cartpole@_here_
  - _self_
name: cartpole
u_max: 50.0   # |F| <= u_max (N)
