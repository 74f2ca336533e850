# rl-baselines3-zoo hyperparameters for PPO (the zoo's hyperparams/ppo.yml format), keyed by env id.
# The same settings as `prosthesis train` (configs/ppo.yaml + the run configs in configs/envs/),
# written the way the zoo reads them:
#
#   python -m rl_zoo3.train --algo ppo --env ProsthesisWalk-v0 --gym-packages prosthesis_env \
#       -conf configs/zoo/ppo.yml
#
# (--gym-packages imports prosthesis_env, which registers the ids.)  learning_rate "lin_X" decays
# linearly from X to 0; policy_kwargs and normalize are Python expressions the zoo evaluates.

# stable-baselines3's PPO defaults shared by every entry (a YAML anchor, as the zoo does)
common: &common
  policy: MlpPolicy
  n_epochs: 10
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5

# The README's task (configs/envs/quickstart.yaml's env_kwargs = the registered defaults,
# prosthesis_env.WALK_TASK), with walk_result_sym's PPO settings for the zoo's own vec envs
# (1.2 M steps, 2 envs, VecNormalize; the batched vector env is prosthesis train's).
ProsthesisWalk-v0: &zoo_walk
  <<: *common
  env_kwargs:
    action_mode: both
    deceleration_weight: 20.0
    comfort_decel_g: 0.5
    deceleration_window_s: null
    asymmetry_weight: 40.0
    failure_penalty: 100.0
  n_envs: 2
  n_timesteps: !!float 1.2e6
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 2048
  batch_size: 512
  learning_rate: lin_3e-4
  gamma: 0.99
  policy_kwargs: "dict(log_std_init=-0.5, ortho_init=True, activation_fn=nn.Tanh, net_arch=[128, 128])"

# configs/envs/drop.yaml (60 000 steps, 2 envs, VecNormalize).
ProsthesisDrop-v0:
  <<: *common
  n_envs: 2
  n_timesteps: !!float 6e4
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 128
  learning_rate: lin_1e-3
  gamma: 0.98
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, activation_fn=nn.Tanh, net_arch=[64, 64])"

# configs/envs/knee.yaml (the semi-active knee, 600 000 steps; 8 envs, VecNormalize).
ProsthesisKnee-v0: &zoo_knee
  <<: *common
  env_kwargs:
    action_mode: knee
    deceleration_weight: 20.0
    comfort_decel_g: 0.5
    asymmetry_weight: 40.0
    failure_penalty: 100.0
  n_envs: 8
  n_timesteps: !!float 6e5
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 512
  learning_rate: lin_3e-4
  gamma: 0.99
  policy_kwargs: "dict(log_std_init=-0.5, ortho_init=True, activation_fn=nn.Tanh, net_arch=[128, 128])"

# the -v1 walk (the tuned gait; prosthesis_env/__init__.py): the same settings
ProsthesisWalk-v1: *zoo_walk
