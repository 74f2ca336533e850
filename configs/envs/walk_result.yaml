# The "real result" run: PPO on ProsthesisWalk-v0 commanding the MR damper's damping AND the spring's
# stiffness, rewarded against stump deceleration above 1 g and against gait asymmetry, 20-s walks.
#
#   prosthesis train --config configs/envs/walk_result.yaml --out runs/walk_result
#   prosthesis evaluate runs/walk_result --controller constant --controller fsm --episodes 20
#
# Budget: about 30 minutes of wall time on this 2-core machine (see README, "The real result").

env_id: ProsthesisWalk-v0
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 1.0
  deceleration_window_s: null # every sub-step, as when this was trained (before the loading window)
  asymmetry_weight: 5.0
  failure_penalty: 100.0

n_envs: 2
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
  n_steps: 2048
  batch_size: 512
  learning_rate: 3.0e-4
  lr_schedule: linear
  gamma: 0.99
  log_std_init: -0.5
