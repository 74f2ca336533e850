# walk_result_window.yaml on the batched vector env (issue 14's fast training): the same task,
# reward and budget, 16 patients stepped in one compiled call, larger rollouts and minibatches.
#
#   prosthesis train --config configs/envs/walk_result_fast.yaml --out runs/walk_result_fast
#   prosthesis evaluate runs/walk_result_fast --controller constant --controller fsm --episodes 20

env_id: ProsthesisWalk-v0
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 0.5
  deceleration_window_s: 0.2  # the 0-200 ms loading window (the registered default since the quick start: the whole stride)
  asymmetry_weight: 40.0      # per unit of |SI| (length + time) at each heel strike
  failure_penalty: 100.0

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
