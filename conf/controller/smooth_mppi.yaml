# SmoothMPPI (torch_mppi.controllers.SmoothMPPI); keys and defaults from the class's signature.
defaults:
  - /schema/controller/smooth_mppi@_here_
  - _self_
name: smooth_mppi
