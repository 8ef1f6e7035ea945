# @package _global_
# MPPI on the torque-controlled 7-joint arm (docs/models.md, "The 7-joint arm reaching round an obstacle"): a lower
# temperature than the default, chosen on the reaching task with a few variants tried (not a study's optimum).
controller:
  lambda_: 0.05
