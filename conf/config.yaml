# torch_mppi: one closed-loop swing-up episode, composed from the groups below.
#   python -m torch_mppi.run system=cartpole controller.num_samples=256
#   python -m torch_mppi.run -m controller.lambda_=0.1,1 sim.seed=0,1 [hydra/launcher=joblib]
defaults:
  - schema_config        # torch_mppi/config.py: the structured schema of this file
  - _self_
  - system: acrobot
  - cost: ${system}_swingup   # the default cost follows the chosen system
  - noise: gaussian
  - controller: mppi
  - sim: default
  - optional tuning: ${system}  # per-system values of other groups (noise std, episode length)
  - experiment: null     # a preset from experiment/, e.g. experiment=acrobot_swingup

device: cpu      # cpu | cuda
dtype: float32   # float32 | float64
threads: null    # torch.set_num_threads; null keeps torch's default
progress: true   # a tqdm progress bar while the episode runs

hydra:
  help:
    app_name: torch_mppi
