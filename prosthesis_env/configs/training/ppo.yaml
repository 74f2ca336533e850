# PPO hyperparameters keyed by environment id, rl-baselines3-zoo style (hyperparams/ppo.yml).
# `prosthesis train` takes the entry of the run's env_id, else `default`; the run config's `ppo:`
# mapping and `--set ppo.NAME=VALUE` go on top.  Names and meanings: agents/run_config.py PPOConfig
# (stable-baselines3's PPO arguments; net_arch / activation_fn / log_std_init / ortho_init go to
# policy_kwargs; lr_schedule: constant or linear).

default:                    # stable-baselines3's own defaults
  policy: MlpPolicy
  learning_rate: 3.0e-4
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  net_arch: [64, 64]
  activation_fn: tanh

ProsthesisDrop-v0:          # 100-step episodes (1 s at 10 ms), one damping command
  policy: MlpPolicy
  learning_rate: 1.0e-3     # a short budget: large steps early...
  lr_schedule: linear       # ...decayed to 0 at total_timesteps (steadier late evaluations)
  n_steps: 256              # per env: rollout = 256 * n_envs steps (~5 drops per env)
  batch_size: 128
  n_epochs: 10
  gamma: 0.98               # the landing's consequences play out within ~0.3 s (30 steps)
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  net_arch: [64, 64]
  activation_fn: tanh
  log_std_init: -1.0        # start with a narrower Gaussian: the action is a damping level

ProsthesisWalk-v0: &walk    # walking: long episodes, richer observation (provisional)
  policy: MlpPolicy
  learning_rate: 3.0e-4
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  net_arch: [128, 128]
  activation_fn: tanh
  log_std_init: -1.0

# the -v1 walk (the tuned gait) and the semi-active knee: as ProsthesisWalk-v0 (YAML aliases)
ProsthesisWalk-v1: *walk
ProsthesisKnee-v0: *walk
