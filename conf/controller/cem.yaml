# CEM (torch_mppi.controllers.CEM); keys and defaults from the class's signature.
defaults:
  - /schema/controller/cem@_here_
  - _self_
name: cem
