"""The run configuration of ``prosthesis train``: its schema, its loading, and what a ``--resume`` may change.

A run is described by one YAML mapping (``configs/envs/drop.yaml``), loaded with
``yaml.safe_load`` into the typed dataclasses below; every field is documented (its ``help`` is
what ``prosthesis train --help`` prints) and validated when it is set, and an unknown key or a bad
value raises :class:`~prosthesis_env.config.ConfigError` naming the dotted field
(``ppo.learning_rate``, ``env_kwargs.alive_weight``), which the CLI turns into exit status 2.

The PPO hyperparameters are resolved like rl-baselines3-zoo's ``hyperparams/ppo.yml``:

1. the :class:`PPOConfig` defaults (stable-baselines3's own);
2. the entry of ``configs/ppo.yaml`` for the run's ``env_id``, else its ``default`` entry;
3. the run config's ``ppo:`` mapping;
4. ``--set ppo.learning_rate=1e-4`` overrides (any dotted field; ``env_kwargs.NAME`` merges).

No torch or stable-baselines3 here (nor gymnasium: the env is built by
:mod:`prosthesis_agents.env_factory`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Optional

from prosthesis_env.config import (  # noqa: F401  (the YAML bounds and parse_assignments: re-exported for agents/)
    MAX_YAML_BYTES,
    MAX_YAML_DEPTH,
    MAX_YAML_NODES,
    ConfigError,
    apply_mapping,
    check_yaml_text,
    load_yaml,
    parse_assignments,
    to_dict,
)

#: ``configs/`` of this checkout (used when a run config does not name its hyperparameter file).
REPO_CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "configs"

ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
LR_SCHEDULES = ("constant", "linear")
POLICIES = ("MlpPolicy",)
START_METHODS = ("auto", "fork", "forkserver", "spawn")
# torch device strings checked here without torch, so a bad one is refused before anything is written
_DEVICE = re.compile(r"^(auto|cpu|mps|cuda(:\d+)?)$")
#: ``vec_env`` choices (agents/vec.py; docs/vector.md)
VEC_ENVS = ("subproc", "dummy", "batched", "auto")

#: Seeds are numpy's (``np.random.seed``): integers in [0, 2**32).  A seed plus an offset (a resumed
#: run's start step, the evaluation episodes') is taken modulo 2**32 (:func:`seed_at`).
SEED_LIMIT = 2**32
#: The most training envs of a run (``n_envs``; a subprocess each with ``vec_env: subproc``).
MAX_N_ENVS = 1024
#: The most env steps of one rollout (``ppo.n_steps * n_envs``: the rollout buffer holds them all).
MAX_ROLLOUT = 2**22
#: The policy and value MLPs: at most this many hidden layers, each of at most MAX_LAYER_SIZE units.
MAX_LAYERS = 16
MAX_LAYER_SIZE = 8192


def _doc(default: Any = dataclasses.MISSING, help: str = "", **kw):
    """A dataclass field with a help string (what ``--help`` and the YAML comments say)."""
    if default is dataclasses.MISSING:
        return field(metadata={"help": help}, **kw)
    return field(default=default, metadata={"help": help}, **kw)


def _check(cond: bool, name: str, message: str, value: Any) -> None:
    if not cond:
        raise ConfigError(f"{name}: {message}, got {_short(value)}")


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (a message stays one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def seed_at(seed: int, offset: int) -> int:
    """``seed + offset`` as a valid seed: modulo 2**32 (a resumed run seeds ``seed + start``)."""
    return (int(seed) + int(offset)) % SEED_LIMIT


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters (stable-baselines3 names; defaults are SB3's own)."""

    policy: str = _doc("MlpPolicy", "policy class (MlpPolicy)")
    learning_rate: float = _doc(3e-4, "Adam step size (> 0); its start value when lr_schedule=linear")
    lr_schedule: str = _doc("constant", "constant, or linear: decays learning_rate to 0 at total_timesteps")
    n_steps: int = _doc(2048, "steps per env per rollout (rollout = n_steps * n_envs)")
    batch_size: int = _doc(64, "minibatch size (>= 2, <= n_steps * n_envs)")
    n_epochs: int = _doc(10, "passes over each rollout")
    gamma: float = _doc(0.99, "discount factor, in (0, 1]")
    gae_lambda: float = _doc(0.95, "GAE lambda, in [0, 1]")
    clip_range: float = _doc(0.2, "PPO clip range (> 0)")
    ent_coef: float = _doc(0.0, "entropy bonus weight (>= 0)")
    vf_coef: float = _doc(0.5, "value loss weight (>= 0)")
    max_grad_norm: float = _doc(0.5, "gradient clipping norm (> 0)")
    target_kl: Optional[float] = _doc(None, "stop an update early past this KL (null: never)")
    normalize_advantage: bool = _doc(True, "normalise advantages per minibatch")
    use_sde: bool = _doc(False, "state-dependent exploration (gSDE)")
    sde_sample_freq: int = _doc(-1, "resample the gSDE noise every N steps (-1: per rollout)")
    net_arch: tuple[int, ...] = _doc((64, 64), "hidden layer sizes of the policy and value MLPs")
    activation_fn: str = _doc("tanh", "hidden activation: tanh, relu, elu, leaky_relu")
    log_std_init: float = _doc(0.0, "initial log standard deviation of the Gaussian policy")
    ortho_init: bool = _doc(True, "orthogonal weight initialisation")

    def __post_init__(self):
        _check(self.policy in POLICIES, "policy", f"choose one of {POLICIES}", self.policy)
        _check(self.learning_rate > 0, "learning_rate", "must be > 0", self.learning_rate)
        _check(self.lr_schedule in LR_SCHEDULES, "lr_schedule", f"choose one of {LR_SCHEDULES}", self.lr_schedule)
        _check(self.n_steps >= 1, "n_steps", "must be >= 1", self.n_steps)
        _check(self.batch_size >= 2, "batch_size", "must be >= 2", self.batch_size)
        _check(self.n_epochs >= 1, "n_epochs", "must be >= 1", self.n_epochs)
        _check(0.0 < self.gamma <= 1.0, "gamma", "must be in (0, 1]", self.gamma)
        _check(0.0 <= self.gae_lambda <= 1.0, "gae_lambda", "must be in [0, 1]", self.gae_lambda)
        _check(self.clip_range > 0, "clip_range", "must be > 0", self.clip_range)
        _check(self.ent_coef >= 0, "ent_coef", "must be >= 0", self.ent_coef)
        _check(self.vf_coef >= 0, "vf_coef", "must be >= 0", self.vf_coef)
        _check(self.max_grad_norm > 0, "max_grad_norm", "must be > 0", self.max_grad_norm)
        _check(self.target_kl is None or self.target_kl > 0, "target_kl", "must be > 0 or null", self.target_kl)
        _check(self.sde_sample_freq >= -1 and self.sde_sample_freq != 0, "sde_sample_freq",
               "must be -1 or >= 1", self.sde_sample_freq)
        _check(1 <= len(self.net_arch) <= MAX_LAYERS, "net_arch",
               f"must be a list of 1 to {MAX_LAYERS} layer sizes", list(self.net_arch))
        _check(all(1 <= int(n) <= MAX_LAYER_SIZE for n in self.net_arch), "net_arch",
               f"layer sizes must be in [1, {MAX_LAYER_SIZE}]", list(self.net_arch))
        _check(self.activation_fn in ACTIVATIONS, "activation_fn", f"choose one of {ACTIVATIONS}", self.activation_fn)


@dataclass(frozen=True)
class VecNormalizeConfig:
    """Running normalisation of observations and rewards (SB3 ``VecNormalize``)."""

    enabled: bool = _doc(True, "wrap the training envs in VecNormalize")
    norm_obs: bool = _doc(True, "normalise observations with running mean / variance")
    norm_reward: bool = _doc(True, "scale rewards by the running std of the discounted return")
    clip_obs: float = _doc(10.0, "clip normalised observations to +-clip_obs (> 0)")
    clip_reward: float = _doc(10.0, "clip normalised rewards to +-clip_reward (> 0)")
    epsilon: float = _doc(1e-8, "added to the variance (> 0)")

    def __post_init__(self):
        _check(self.clip_obs > 0, "clip_obs", "must be > 0", self.clip_obs)
        _check(self.clip_reward > 0, "clip_reward", "must be > 0", self.clip_reward)
        _check(self.epsilon > 0, "epsilon", "must be > 0", self.epsilon)


@dataclass(frozen=True)
class ConstraintConfig:
    """Gait symmetry as a constraint (PPO-Lagrangian, agents/constraint.py): the walking envs'
    asymmetry weights become Lagrange multipliers that hold the mean |step SIs| under a bound."""

    enabled: bool = _doc(False, "hold |step-length SI| and |step-time SI| under their bounds by Lagrange "
                                "multipliers in place of the fixed asymmetry weights (walking envs)")
    bound_length: Optional[float] = _doc(None, "bound on the mean |step-length SI| (a fraction; null: the "
                                               "sized constant device's on the eval episodes + margin)")
    bound_time: Optional[float] = _doc(None, "bound on the mean |step-time SI| (null: as bound_length)")
    margin: float = _doc(0.01, "added to the constant device's |SI| for a null bound (0.01: 1 point)")
    multiplier_lr: float = _doc(50.0, "dual-ascent step per rollout, per unit of |SI| above the bound (> 0)")
    initial_multiplier: Optional[float] = _doc(None, "both multipliers at step 0 (null: env_kwargs.asymmetry_weight "
                                                     "and asymmetry_time_weight, else the env's default 5)")
    max_multiplier: float = _doc(200.0, "upper clip of each multiplier (> 0)")

    def __post_init__(self):
        for name in ("bound_length", "bound_time", "initial_multiplier"):
            v = getattr(self, name)
            _check(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 <= v < math.inf),
                   name, "must be a number >= 0 or null", v)
        _check(0.0 <= self.margin < 1.0, "margin", "must be in [0, 1)", self.margin)
        _check(0.0 < self.multiplier_lr < math.inf, "multiplier_lr", "must be > 0", self.multiplier_lr)
        _check(0.0 < self.max_multiplier < math.inf, "max_multiplier", "must be > 0", self.max_multiplier)


@dataclass(frozen=True)
class RunConfig:
    """One training run: the environment, the budget, evaluation, checkpoints, PPO."""

    env_id: str = _doc("ProsthesisDrop-v0", "registered Gymnasium id of the environment")
    env_kwargs: dict = _doc(help="keyword arguments of gymnasium.make (the env docstring's Arguments); "
                                 "a mapping for a dataclass argument (e.g. damper) sets its fields",
                            default_factory=dict)
    n_envs: int = _doc(4, "parallel training envs (see vec_env)")
    vec_env: str = _doc("subproc", "how the n_envs envs run: batched (the env's native vector env, one compiled "
                                   "call for all; docs/vector.md), subproc (SubprocVecEnv; DummyVecEnv when 1), "
                                   "dummy (DummyVecEnv), auto (batched where the env has one and runs on "
                                   "backend lcp, else subproc)")
    total_timesteps: int = _doc(100_000, "training budget in env steps (all envs together)")
    seed: int = _doc(0, "seed of torch, numpy, the envs (env i gets seed + i) and the eval episodes")
    eval_freq: int = _doc(10_000, "evaluate every this many env steps (0: only at the end)")
    eval_episodes: int = _doc(10, "episodes per evaluation (fixed seeds, deterministic policy)")
    checkpoint_freq: int = _doc(10_000, "checkpoint every this many env steps (0: only at the end)")
    keep_checkpoints: int = _doc(3, "rolling checkpoints kept in checkpoints/")
    vecnormalize: VecNormalizeConfig = _doc(help="VecNormalize settings", default_factory=VecNormalizeConfig)
    ppo: PPOConfig = _doc(help="PPO hyperparameters (over configs/ppo.yaml)", default_factory=PPOConfig)
    constraint: ConstraintConfig = _doc(help="gait symmetry as a constraint (PPO-Lagrangian)",
                                        default_factory=ConstraintConfig)
    ppo_hyperparams: Optional[str] = _doc(
        None, "zoo-style PPO file keyed by env id (relative to this config); null: the nearest "
              "ppo.yaml in this config's folder or its parent, else configs/ppo.yaml")
    start_method: str = _doc("auto", "SubprocVecEnv start method: auto (fork on Linux when single-threaded, "
                                     "else forkserver), fork, forkserver, spawn")
    torch_threads: int = _doc(1, "torch intra-op threads (0: torch's default)")
    device: str = _doc("cpu", "torch device (cpu, cuda, auto)")

    def __post_init__(self):
        _check(isinstance(self.env_id, str) and self.env_id != "", "env_id", "must be a non-empty string", self.env_id)
        _check(isinstance(self.env_kwargs, Mapping), "env_kwargs", "expected a mapping", self.env_kwargs)
        _check(1 <= self.n_envs <= MAX_N_ENVS, "n_envs", f"must be in [1, {MAX_N_ENVS}]", self.n_envs)
        _check(self.total_timesteps >= 1, "total_timesteps", "must be >= 1", self.total_timesteps)
        _check(self.seed >= 0, "seed", "must be >= 0", self.seed)
        _check(self.seed < SEED_LIMIT, "seed", "must be < 2**32 = 4294967296 (numpy's seeds)", self.seed)
        _check(self.eval_freq >= 0, "eval_freq", "must be >= 0", self.eval_freq)
        _check(self.eval_episodes >= 1, "eval_episodes", "must be >= 1", self.eval_episodes)
        _check(self.checkpoint_freq >= 0, "checkpoint_freq", "must be >= 0", self.checkpoint_freq)
        _check(self.keep_checkpoints >= 1, "keep_checkpoints", "must be >= 1", self.keep_checkpoints)
        _check(self.start_method in START_METHODS, "start_method", f"choose one of {START_METHODS}",
               self.start_method)
        _check(self.vec_env in VEC_ENVS, "vec_env", f"choose one of {VEC_ENVS}", self.vec_env)
        _check(self.torch_threads >= 0, "torch_threads", "must be >= 0", self.torch_threads)
        _check(isinstance(self.device, str) and bool(_DEVICE.match(self.device)), "device",
               "choose auto, cpu, cuda, cuda:N or mps", self.device)
        rollout = self.ppo.n_steps * self.n_envs
        if rollout > MAX_ROLLOUT:
            raise ConfigError(f"n_envs: ppo.n_steps * n_envs (one rollout, held in memory) must be <= {MAX_ROLLOUT}, "
                              f"got {self.ppo.n_steps} * {self.n_envs} = {rollout}")
        _check(self.ppo.batch_size <= rollout, "ppo.batch_size",
               f"must be <= ppo.n_steps * n_envs = {rollout}", self.ppo.batch_size)

    @property
    def rollout_size(self) -> int:
        return self.ppo.n_steps * self.n_envs

    def to_dict(self) -> dict[str, Any]:
        d = to_dict(self)
        d["env_kwargs"] = plain_data(dict(self.env_kwargs))
        return d


def plain_data(value):
    """YAML/JSON-ready copy (tuples as lists, nested mappings as dicts)."""
    if isinstance(value, Mapping):
        return {str(k): plain_data(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_data(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return plain_data(to_dict(value))
    return value


def field_help(cls=RunConfig, prefix: str = "") -> list[tuple[str, str, str]]:
    """``(dotted name, default, help)`` for every field of the config tree (for ``--help``)."""
    rows = []
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        hint = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(hint):
            rows.extend(field_help(hint, prefix=f"{name}."))
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:  # pragma: no cover
            default = ""
        default = list(default) if isinstance(default, tuple) else default
        rows.append((name, json.dumps(default), f.metadata.get("help", "")))
    return rows


# ---- loading -------------------------------------------------------------------------------------

def _hyperparams_path(explicit: Optional[str], config_path: Optional[pathlib.Path]) -> Optional[pathlib.Path]:
    base = config_path.parent if config_path is not None else pathlib.Path.cwd()
    if explicit:
        p = pathlib.Path(explicit)
        p = p if p.is_absolute() else base / p
        if not p.is_file():
            raise ConfigError(f"ppo_hyperparams: file not found: {p}")
        return p
    for candidate in (base / "ppo.yaml", base.parent / "ppo.yaml", REPO_CONFIGS / "ppo.yaml"):
        if candidate.is_file():
            return candidate
    return None


def resolve_ppo(env_id: str, hyperparams: Optional[pathlib.Path]) -> tuple[dict[str, Any], str]:
    """The zoo-style file's entry for ``env_id`` (else its ``default``), checked against
    :class:`PPOConfig`.  Returns the mapping and a note saying where it came from."""
    if hyperparams is None:
        return {}, "built-in PPO defaults"
    data = yaml_numbers(load_yaml(hyperparams))
    for key, value in data.items():
        if not isinstance(value, Mapping):
            raise ConfigError(f"{hyperparams}: entry {key!r} must be a mapping of PPO hyperparameters")
    key = env_id if env_id in data else ("default" if "default" in data else None)
    if key is None:
        return {}, f"{hyperparams} (no entry for {env_id} nor default: built-in PPO defaults)"
    try:
        apply_mapping(PPOConfig(), data[key], prefix="ppo.")
    except ConfigError as exc:
        raise ConfigError(f"{hyperparams} [{key}]: {exc}") from None
    return dict(data[key]), f"{hyperparams} [{key}]"


def deep_merge(base: Mapping, extra: Mapping) -> dict:
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def nest_dotted(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``{"ppo.learning_rate": 1e-4}`` -> ``{"ppo": {"learning_rate": 1e-4}}`` (later keys win)."""
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        parts = [p for p in str(key).split(".")]
        if any(p == "" for p in parts):
            raise ConfigError(f"override {key!r}: empty component in the dotted name")
        nested: Any = value
        for part in reversed(parts):
            nested = {part: nested}
        out = deep_merge(out, nested)
    return out


_SCI = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def yaml_numbers(value):
    """Numbers PyYAML leaves as strings (YAML 1.1 needs a dot: ``1e-4`` is a string, ``1.0e-4`` a
    float) turned into floats, through nested mappings and lists."""
    if isinstance(value, str) and _SCI.match(value.strip()):
        return float(value)
    if isinstance(value, Mapping):
        return {k: yaml_numbers(v) for k, v in value.items()}
    if isinstance(value, list):
        return [yaml_numbers(v) for v in value]
    return value


def load_run_config(
    path: Optional[str | os.PathLike] = None,
    overrides: Optional[Mapping[str, Any]] = None,
) -> tuple[RunConfig, list[str]]:
    """Build a :class:`RunConfig` from a YAML file (or defaults) and dotted overrides.

    The file, the overrides (``env_kwargs.NAME`` merges into the env kwargs) and the PPO entry of
    the hyperparameter file are merged first and validated once, so the check across fields
    (``ppo.batch_size <= ppo.n_steps * n_envs``) sees the final values.  Returns the config and
    notes on where its parts came from (for the resolved ``config.yaml``).
    """
    config_path = pathlib.Path(path).resolve() if path is not None else None
    data = dict(load_yaml(config_path)) if config_path is not None else {}
    notes = [f"run config: {config_path}" if config_path else "run config: built-in defaults"]
    data = yaml_numbers(data)
    overrides = yaml_numbers(dict(overrides or {}))
    if overrides:
        notes.append("overrides: " + " ".join(f"{k}={v!r}" for k, v in overrides.items()))
        data = deep_merge(data, nest_dotted(overrides))
    env_id = data.get("env_id", RunConfig.env_id)
    hp = data.get("ppo_hyperparams")
    if not isinstance(env_id, str):
        raise ConfigError(f"env_id: expected a string, got {env_id!r}")
    if hp is not None and not isinstance(hp, str):
        raise ConfigError(f"ppo_hyperparams: expected a path string, got {hp!r}")
    entry, note = resolve_ppo(env_id, _hyperparams_path(hp, config_path))
    notes.append(f"ppo: {note}, then the run config's ppo: and --set ppo.*")
    ppo = data.get("ppo", {})
    if ppo is None:
        ppo = {}
    if not isinstance(ppo, Mapping):
        raise ConfigError(f"ppo: expected a mapping, got {ppo!r}")
    data["ppo"] = deep_merge(entry, ppo)
    if data.get("env_kwargs") is None:
        data["env_kwargs"] = {}
    return apply_mapping(RunConfig(), data), notes


# ---- what a --resume may change -----------------------------------------------------------------

#: The PPO settings a ``--resume`` applies to the loaded model (its optimiser schedule; none of them
#: changes the network or what the saved statistics mean).
RESUMABLE_PPO = ("learning_rate", "lr_schedule", "batch_size", "n_epochs", "clip_range", "ent_coef",
                 "vf_coef", "max_grad_norm", "target_kl")
#: Every key a ``--resume`` may change: the budget, the cadence of evaluations and checkpoints, how the
#: run is executed, and :data:`RESUMABLE_PPO`.  ``env_kwargs.*`` may change too as long as the env's
#: observation and action spaces stay those of the saved model (``prosthesis train`` checks them).
#: Any other change (env_id, seed, vecnormalize.*, the network, gamma, n_steps, ...) describes a
#: different model and is refused.
RESUMABLE_KEYS = ("total_timesteps", "eval_freq", "eval_episodes", "checkpoint_freq", "keep_checkpoints",
                  "n_envs", "start_method", "torch_threads", "device") + tuple(f"ppo.{k}" for k in RESUMABLE_PPO)

_UNSET = "(unset)"


def dotted_leaves(value: Any, keep_empty: bool = False, prefix: str = "") -> dict[str, Any]:
    """``{dotted key: value}`` of every leaf of nested mappings, in order.  An empty mapping has no
    leaves ({} and {a: 1} differ in "a" only), unless ``keep_empty``: then it is a leaf ``{}``
    (an override that replaces a mapping with an empty one)."""
    if isinstance(value, Mapping) and (value or not keep_empty or not prefix):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(dotted_leaves(v, keep_empty, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: value}


def config_changes(stored: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, tuple[Any, Any]]:
    """``{dotted key: (stored value, new value)}`` for every leaf of two resolved run configs that
    differs.  ``ppo_hyperparams`` is left out: a run's ``config.yaml`` stores null there, its
    ``ppo:`` being complete; a field the stored config lacks counts as its default."""
    a = dotted_leaves(plain_data({k: v for k, v in stored.items() if k != "ppo_hyperparams"}))
    b = dotted_leaves(plain_data({k: v for k, v in new.items() if k != "ppo_hyperparams"}))
    # a field added since the stored config was written held its default then: not a change
    defaults = dotted_leaves(RunConfig().to_dict())
    return {k: (a.get(k, _UNSET), b.get(k, _UNSET)) for k in sorted(set(a) | set(b))
            if a.get(k, defaults.get(k, _UNSET)) != b.get(k, _UNSET)}


def refused_on_resume(changes: Mapping[str, tuple[Any, Any]]) -> list[str]:
    """The changes of :func:`config_changes` a ``--resume`` may not make, as ``key: old -> new``."""
    return [f"{k}: {old!r} -> {new!r}" for k, (old, new) in changes.items()
            if k not in RESUMABLE_KEYS and not k.startswith("env_kwargs.")]
