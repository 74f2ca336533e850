"""Training and evaluation of prosthesis impedance policies (PPO with stable-baselines3).

The only part of the project that imports torch and stable-baselines3; ``import prosthesis_agents`` itself
stays light (the heavy imports happen inside :mod:`prosthesis_agents.train` and when a saved model is loaded).

* :mod:`prosthesis_agents.config`: one import for the run configuration, the run's env and the run folder
  (it re-exports the three rooms below).
* :mod:`prosthesis_agents.run_config`: the run configuration (typed, documented dataclasses, YAML keyed like
  rl-baselines3-zoo), its loading, what a ``--resume`` may change.
* :mod:`prosthesis_agents.env_factory`: the run's env, its ``env_kwargs`` checked against the constructor.
* :mod:`prosthesis_agents.run_files`: the run folder's layout and atomic file writes.
* :mod:`prosthesis_agents.train`: ``prosthesis train``: PPO over vectorised envs, VecNormalize, checkpoints,
  periodic evaluation, ``--resume``.
* :mod:`prosthesis_agents.runlock`: one trainer per run folder (the lock file ``train.lock``), and stopping
  on SIGTERM / Ctrl-C at safe points only.
* :mod:`prosthesis_agents.safe_format`: the run folder's models and statistics as data (``.pt``, ``.npz``),
  loaded without running code; ``python -m prosthesis_agents.safe_format RUN`` converts an older folder.
* :mod:`prosthesis_agents.checkpoints`: where a ``--resume`` continues (the newest checkpoint that loads).
* :mod:`prosthesis_agents.callbacks`: the training callback (evaluation, best model, rolling checkpoints,
  progress line).
* :mod:`prosthesis_agents.baselines`: the classical controllers as policies (``predict(obs)``), keyed by
  (env id, controller name).
* :mod:`prosthesis_agents.evaluate`: ``prosthesis evaluate``: saved policies and classical controllers through
  one episode loop, a table / JSON / plot / video.
* :mod:`prosthesis_agents.episodes`: that episode loop and the aggregation (mean ± sd, the table).
* :mod:`prosthesis_agents.policies`: trained policies, loaded (the model and its frozen VecNormalize statistics).
* :mod:`prosthesis_agents.media`: the evaluation's plot and video.
* :mod:`prosthesis_agents.cli`: registers the ``train`` and ``evaluate`` sub-commands.
"""

__all__ = ["config", "run_config", "env_factory", "run_files", "runlock", "safe_format", "checkpoints", "train",
           "evaluate", "episodes", "policies", "media", "baselines", "callbacks", "cli"]
