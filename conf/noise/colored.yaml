# Coloured knot perturbations (torch_mppi.noise.ColoredNoise): power spectrum 1/f^beta along the horizon
# (beta 0 white, 1 pink, 2 red), marginal N(0, std^2 I) or N(0, sigma). The default std follows the system.
defaults:
  - /schema/noise/colored@_here_
  - _self_
name: colored
