# Resolved run config written by `prosthesis train` on 2026-12-15 22:56:12.
# run config: /work/main/configs/envs/walk_headline.yaml
# overrides: env_id='ProsthesisWalk-v1' seed=3
# ppo: /work/main/configs/ppo.yaml [ProsthesisWalk-v1], then the run config's ppo: and --set ppo.*
# Reproduce: prosthesis train --config THIS_FILE --out NEW_DIR
env_id: ProsthesisWalk-v1
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0
  comfort_decel_g: 0.5
  deceleration_window_s: null
  asymmetry_weight: 40.0
  failure_penalty: 100.0
  randomize:
    mass_kg: [55.0, 100.0]
    height_m: [1.7, 1.9]
    friction: [0.6, 1.0]
    beta_scale: [0.8, 1.25]
    tau_s: [0.01, 0.02]
n_envs: 16
vec_env: batched
total_timesteps: 1200000
seed: 3
eval_freq: 100000
eval_episodes: 4
checkpoint_freq: 50000
keep_checkpoints: 3
vecnormalize: {enabled: true, norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0,
  epsilon: 1.0e-08}
ppo:
  policy: MlpPolicy
  learning_rate: 0.0003
  lr_schedule: linear
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  normalize_advantage: true
  use_sde: false
  sde_sample_freq: -1
  net_arch: [128, 128]
  activation_fn: tanh
  log_std_init: -0.5
  ortho_init: true
ppo_hyperparams: null
start_method: auto
torch_threads: 1
device: cpu
