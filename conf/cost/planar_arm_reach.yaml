# reach_cost (torch_mppi.costs): squared distance of the end effector to the target (batched forward kinematics
# of the URDF through pytorch-kinematics) + control + joint-limit penalty; terminal: the distance, weighted.
# The target is a plane point (x, y), y up; the run succeeds within `tolerance` m over the last second.
defaults:
  - /schema/cost/reach@_here_
  - _self_
name: reach
target: [0.3, 0.8]
