# torch_mppi: one closed-loop swing-up episode, composed from the groups below.
#   python -m torch_mppi.run system=cartpole controller.num_samples=256
#   python -m torch_mppi.run -m controller.lambda_=0.1,1 sim.seed=0,1 [hydra/launcher=joblib]
defaults:
  - schema_config        # torch_mppi/config.py: the structured schema of this file
  - _self_
  - system: acrobot
  - cost: ${system}           # the system's default cost: cost/SYSTEM.yaml names it (a swing-up, or an arm's reach)
  - noise: gaussian
  - controller: mppi
  - sim: default
  - model: exact              # exact (the system's own equations) | learned (a network fitted as it runs)
  - plant: model              # model (the system's equations, RK4) | mujoco (MuJoCo's model of it: pip install mujoco)
  - risk: mean                # the risk over the models a sample is planned through (model.members > 1)
  - optional system_defaults: ${system}  # per-system values of other groups (noise std, episode length)
  - optional tuned: ${controller}_${system}  # a controller's tuned settings for the system (tuned/)
  - experiment: null     # a preset from experiment/, e.g. experiment=acrobot_swingup

device: cpu      # cpu | cuda
dtype: float32   # float32 | float64
threads: null    # torch.set_num_threads; null keeps torch's default
progress: true   # a tqdm progress bar while the episode runs

recording:       # the Rerun recording, recording.rrd in the run's folder (python -m torch_mppi.view RUN_DIR)
  enabled: true  # false: no Rerun stream at all
  best: 32       # highest-weight sampled rollouts drawn per step (as tip paths, coloured by weight)
  random: 8      # and this many samples drawn at random (among all K)
  max_points: 8  # points per drawn tip path at most (subsampled in time)
  trail_steps: 300   # steps of the tip's trail
  plan: mean     # mean (weighted mean of the sampled trajectories, free) | rollout (the updated plan through the model)
  send_every: 100 # steps buffered before they are written to the file (fewer writes: a smaller index in memory)
  footer: auto   # the file's footer, an index of every chunk held in memory until the end: auto (episodes of up to 20,000 steps) | true | false

hydra:
  help:
    app_name: torch_mppi
