# Run config for `prosthesis train` on the walking env with its registered defaults (the result
# configs walk_result_*.yaml set the reward weights of the README's result).
#
#   prosthesis train --config configs/envs/walk.yaml --out runs/walk
#   prosthesis evaluate runs/walk --controller constant --controller fsm
#
# Keys: `prosthesis train --help`; PPO hyperparameters: configs/ppo.yaml [ProsthesisWalk-v0].

env_id: ProsthesisWalk-v0
env_kwargs: {}
