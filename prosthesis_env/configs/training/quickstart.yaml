# The README's quick start (`make run` = `prosthesis quickstart`): PPO on the walking patient in a
# few minutes on 2 cores, then the policy beside the constant and finite-state devices on 20 seeds.
#
# walk_result_fast.yaml's task, budget and batched vector env, with the stump penalised over the
# whole stride (deceleration_window_s: null).  A reward that counts only the 0-200 ms loading
# window lets the policy move the stump's load out of it: walk_result_fast's policy cuts the
# window's peak by 41 % while its stride peak rises 15 % above the constant device's, with no
# stride peak left inside the window (README, "The quick start's result").
#
#   prosthesis quickstart                                    # trains into runs/quickstart, compares
#   prosthesis train --config configs/envs/quickstart.yaml --out runs/q2   # the training alone

env_id: ProsthesisWalk-v1
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 0.5
  deceleration_window_s: null # over the whole stride, not only 0-200 ms after the prosthetic heel strike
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
