# LogMPPI (torch_mppi.controllers.LogMPPI); keys and defaults from the class's signature.
defaults:
  - /schema/controller/log_mppi@_here_
  - _self_
name: log_mppi
