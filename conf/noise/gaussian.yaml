# Knot perturbations eps ~ N(0, Sigma): Sigma = std^2 I, or a full covariance sigma (nu x nu), which then
# replaces std. The default std follows the system (system_defaults/).
defaults:
  - /schema/noise/gaussian@_here_
  - _self_
name: gaussian
