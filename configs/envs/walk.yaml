# Run config for `prosthesis train` on the walking env with its registered defaults: the README's
# task (prosthesis_env.WALK_TASK, the quick start's reward), here on SB3's subprocess envs and
# configs/ppo.yaml's hyperparameters (configs/envs/quickstart.yaml: the batched env, minutes).
#
#   prosthesis train --config configs/envs/walk.yaml --out runs/walk
#   prosthesis evaluate runs/walk --controller constant --controller fsm
#
# Keys: `prosthesis train --help`; PPO hyperparameters: configs/ppo.yaml [ProsthesisWalk-v0].

env_id: ProsthesisWalk-v0
env_kwargs: {}
