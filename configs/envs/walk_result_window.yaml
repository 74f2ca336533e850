# The real result on the corrected stump measure (the gait-cycle issue): PPO on ProsthesisWalk-v0
# commanding the MR damper's damping AND the spring's stiffness, rewarded against the stump's
# deceleration in the loading window (0-200 ms after the prosthetic heel strike) and against gait
# asymmetry, 20-s walks.  The settings and budget of walk_result_sym.yaml (the first result, on the
# old gait and the whole-stride measure), except the comfort threshold: the constant device's
# windowed peak is about 1.1 g on the new gait, so the old 1.0 g threshold would leave almost
# nothing to penalise; 0.5 g keeps the term informative.
#
#   prosthesis train --config configs/envs/walk_result_window.yaml --out runs/walk_result_window
#   prosthesis evaluate runs/walk_result_window --controller constant --controller fsm --episodes 20
#
# Budget: about 30 minutes of wall time on this 2-core machine (see README, "The real result").

env_id: ProsthesisWalk-v0
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 0.5
  deceleration_window_s: 0.2  # the 0-200 ms loading window (the registered default since the quick start: the whole stride)
  asymmetry_weight: 40.0      # per unit of |SI| (length + time) at each heel strike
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
