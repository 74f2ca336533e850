# Run config for `prosthesis train`: PPO on ProsthesisDrop-v0 (the paper's two-body prosthesis
# drop with a semi-active MR damper; one action: the damping command, -1 = beta_min, +1 = beta_max).
#
#   prosthesis train --config configs/envs/drop.yaml --out runs/quickstart
#   prosthesis evaluate runs/quickstart --controller constant
#
# Every key is documented in `prosthesis train --help` (agents/run_config.py RunConfig).  PPO
# hyperparameters come from configs/ppo.yaml [ProsthesisDrop-v0]; the `ppo:` mapping below and
# `--set ppo.NAME=VALUE` go on top.  Budget: a few minutes on a 2-core machine.

env_id: ProsthesisDrop-v0
env_kwargs: {}              # gymnasium.make kwargs (see the env's docstring), e.g. alive_weight: 0.1

n_envs: 2                   # SubprocVecEnv workers (1: DummyVecEnv in-process)
total_timesteps: 60000      # env steps, all envs together (600 drops)
seed: 0

eval_freq: 10000            # evaluate every 10 000 steps on 20 fixed-seed drops, deterministic
eval_episodes: 20           # (training_curve.png, best_model.zip)
checkpoint_freq: 5000       # resume point every 5 000 steps; keep the last 3
keep_checkpoints: 3

vecnormalize:               # running normalisation of observations and rewards
  enabled: true
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0

ppo: {}                     # e.g. {learning_rate: 1.0e-4}; the rest from configs/ppo.yaml
