# The headline over seeds (issue 14): quickstart.yaml with domain randomisation inside the
# patient ranges that hold (docs/walking.md) and the device's β range and lag, trained over 5 seeds:
#
#   prosthesis sweep --config configs/envs/walk_headline.yaml --seeds 5 --out runs/headline --num-cpus 2 --cpus-per-trial 2
#
env_id: ProsthesisWalk-v0
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 0.5
  deceleration_window_s: null # the whole stride, as the quick start (configs/envs/quickstart.yaml says why)
  asymmetry_weight: 40.0      # per unit of |SI| (length + time) at each heel strike
  failure_penalty: 100.0
  randomize:
    mass_kg: [55.0, 100.0]
    height_m: [1.70, 1.90]
    friction: [0.6, 1.0]
    beta_scale: [0.8, 1.25]
    tau_s: [0.01, 0.02]

n_envs: 16
vec_env: batched
total_timesteps: 1200000
seed: 0

eval_freq: 100000
eval_episodes: 4
checkpoint_freq: 50000
keep_checkpoints: 3

vecnormalize:
  enabled: true
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0

ppo:
  n_steps: 256               # x 16 envs: 4096 steps a rollout
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  lr_schedule: linear
  gamma: 0.99
  log_std_init: -0.5
