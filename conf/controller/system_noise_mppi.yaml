# SystemNoiseMPPI (torch_mppi.controllers.SystemNoiseMPPI); keys and defaults from the class's signature.
defaults:
  - /schema/controller/system_noise_mppi@_here_
  - _self_
name: system_noise_mppi
