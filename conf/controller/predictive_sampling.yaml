# PredictiveSampling (torch_mppi.controllers.PredictiveSampling); keys and defaults from the class's signature.
defaults:
  - /schema/controller/predictive_sampling@_here_
  - _self_
name: predictive_sampling
