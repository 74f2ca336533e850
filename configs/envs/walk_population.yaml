# Issue 29's headline, set up: PPO trained on the population of transfemoral users (height 1.50-2.00 m,
# BMI 18-35, ground mu 0.5-1.2, the device's beta range x0.8-1.25 and lag 10-20 ms), observing whom it
# is fitted to (observe_fitting: the patient's mass and height, the design k and beta), with the step
# SIs held by a constraint (PPO-Lagrangian: docs/usage.md, "Symmetry as a constraint") under the sized
# constant device's |SI| + 1 point instead of a fixed weight (asymmetry_weight is the multipliers'
# start).  Over 5 seeds, on the held-out population and the out-of-range set:
#
#   prosthesis sweep --config configs/envs/walk_population.yaml --seeds 5 --out runs/population \
#       --eval-envs configs/eval/population.yaml --num-cpus 2 --cpus-per-trial 2
#   (the ablation without the constraint: add --grid constraint.enabled=true,false)
#
# On ProsthesisWalk-v1 until the patient issue's ProsthesisWalk-v2 exists (issue 26): not yet run.
env_id: ProsthesisWalk-v1
env_kwargs:
  action_mode: both
  deceleration_weight: 20.0   # per g² above the comfort threshold, averaged over the sub-steps
  comfort_decel_g: 0.5
  deceleration_window_s: null # the whole stride, as the headline
  asymmetry_weight: 40.0      # the multipliers' start (the headline's weight)
  failure_penalty: 100.0
  observe_fitting: true
  randomize:
    height_m: [1.50, 2.00]
    bmi: [18.0, 35.0]
    friction: [0.5, 1.2]
    beta_scale: [0.8, 1.25]
    tau_s: [0.01, 0.02]

constraint:
  enabled: true
  margin: 0.01

n_envs: 16
vec_env: batched
total_timesteps: 1200000
seed: 0

eval_freq: 100000
eval_episodes: 20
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
