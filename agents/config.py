"""The run configuration of ``prosthesis train``, the run folder's layout, and atomic file writes:
one import for the three rooms that hold them.

* :mod:`prosthesis_agents.run_config`: the typed, documented run config (:class:`RunConfig`,
  :class:`PPOConfig`, :class:`VecNormalizeConfig`), its loading (:func:`load_run_config`, the PPO
  hyperparameters resolved like rl-baselines3-zoo's) and what a ``--resume`` may change
  (:data:`RESUMABLE_KEYS`, :func:`config_changes`);
* :mod:`prosthesis_agents.env_factory`: the run's env, its ``env_kwargs`` checked
  (:func:`env_constructor_kwargs`, :func:`make_env`, :func:`validate_env`);
* :mod:`prosthesis_agents.run_files`: the run folder (:class:`RunPaths`) and its atomic writes
  (:func:`atomic_write_json`, ...).

An unknown key or a bad value raises :class:`~prosthesis_env.config.ConfigError` naming the
dotted field, which the CLI turns into exit status 2.  No torch or stable-baselines3 here.
"""

from __future__ import annotations

from prosthesis_env.config import ConfigError

from .env_factory import env_constructor_kwargs, make_env, validate_env
from .run_config import (
    MAX_LAYER_SIZE,
    MAX_LAYERS,
    MAX_N_ENVS,
    MAX_ROLLOUT,
    REPO_CONFIGS,
    RESUMABLE_KEYS,
    RESUMABLE_PPO,
    SEED_LIMIT,
    PPOConfig,
    RunConfig,
    VecNormalizeConfig,
    config_changes,
    deep_merge,
    dotted_leaves,
    field_help,
    load_run_config,
    load_yaml,
    nest_dotted,
    parse_assignments,
    plain_data,
    refused_on_resume,
    resolve_ppo,
    seed_at,
    yaml_numbers,
)
from .run_files import (
    RunPaths,
    atomic_save,
    atomic_write,
    atomic_write_json,
    atomic_write_text,
    atomic_write_yaml,
    check_writable_folder,
    json_default,
    read_json,
)

__all__ = [
    "PPOConfig",
    "VecNormalizeConfig",
    "RunConfig",
    "RunPaths",
    "ConfigError",
    "REPO_CONFIGS",
    "SEED_LIMIT",
    "MAX_N_ENVS",
    "MAX_ROLLOUT",
    "MAX_LAYERS",
    "MAX_LAYER_SIZE",
    "load_run_config",
    "load_yaml",
    "parse_assignments",
    "seed_at",
    "RESUMABLE_KEYS",
    "RESUMABLE_PPO",
    "config_changes",
    "refused_on_resume",
    "resolve_ppo",
    "env_constructor_kwargs",
    "validate_env",
    "make_env",
    "atomic_write",
    "atomic_save",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_write_yaml",
    "check_writable_folder",
    "read_json",
    "field_help",
    "deep_merge",
    "dotted_leaves",
    "nest_dotted",
    "plain_data",
    "yaml_numbers",
    "json_default",
]
