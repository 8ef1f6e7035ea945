# Any robot from its URDF file (torch_mppi.systems.RigidBodySystem): a fixed-base tree of revolute, continuous,
# prismatic and fixed joints, torque controlled; state = each moving joint's position beside its rate, in the tree's
# depth-first order; control = one torque (a force on a prismatic joint) per actuated joint. The URDF's <inertial>
# masses and inertias, <dynamics damping friction> and <limit effort> are read; gravity along the world's -z.
# sim.mismatch varies the link masses (m_<link>). The defaults are the packaged acrobot's: with a robot of your own
# give its file and its upright pose (or null: the home pose), e.g.
#   python -m torch_mppi.run system=urdf system.urdf=path/to/robot.urdf system.upright=[3.1416,0,0]
defaults:
  - /schema/system/urdf@_here_
  - _self_
name: urdf
urdf: acrobot     # a .urdf file's path, or a packaged name (acrobot, two_link_arm, arm7_torque, planar_arm, arm7)
actuated: null    # the driven joints' names; null: every moving joint with a <limit effort> > 0
end_link: null    # the end effector (the tip rule, a reach cost's point); null: "tip" if there is one, else the last joint's child
home: null        # the start at rest, one position per moving joint; null: all zero
upright: [3.141592653589793, 0.0]  # the goal at rest (the swing-up cost and the success rule); null: home
u_max: null       # |tau_i| <= u_max, a number or one per actuated joint; null: the URDF's efforts
u_min: null
armature: 0.0     # kg m^2 per joint: a drive's reflected rotor inertia, added to the mass matrix's diagonal
gravity_compensation: false  # true: the drives add the nominal model's gravity torques to u (every joint actuated)
