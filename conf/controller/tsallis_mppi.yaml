# TsallisMPPI (torch_mppi.controllers.TsallisMPPI); keys and defaults from the class's signature.
defaults:
  - /schema/controller/tsallis_mppi@_here_
  - _self_
name: tsallis_mppi
