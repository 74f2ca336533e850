# Run config for `prosthesis train` on the walking env (placeholder: the walk env's engineer
# fills env_kwargs and the budget once ProsthesisWalk-v0 is registered).
#
#   prosthesis train --config configs/envs/walk.yaml --out runs/walk
#   prosthesis evaluate runs/walk --controller constant --controller fsm
#
# Keys: `prosthesis train --help`; PPO hyperparameters: configs/ppo.yaml [ProsthesisWalk-v0].

env_id: ProsthesisWalk-v0
env_kwargs: {}
