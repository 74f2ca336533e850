"""The sweep's plan: its grid of configurations, its trials' run folders and their state, and the
eval sets every finished trial and classical controller is evaluated on (``prosthesis sweep``,
:mod:`prosthesis_agents.sweep`)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import pathlib
import re
from collections.abc import Mapping, Sequence
from typing import Any, Optional

from prosthesis_env.config import ConfigError, parse_assignments

from . import config as cfgmod
from .run_config import load_yaml

EVALUATION_FILE = "sweep_evaluation.json"
#: The one eval set of a sweep without ``--eval-envs``: the trial's own training env.
TRAIN_SET = "train"
DEFAULT_EVAL_SETS: tuple[tuple[str, dict[str, Any]], ...] = ((TRAIN_SET, {}),)
DID_NOT_FINISH = "did not finish (the sweep was interrupted?): continue it with --resume"



# ---- the plan ------------------------------------------------------------------------------------


def _split_values(text: str) -> list[str]:
    """``1e-4,3e-4`` -> two values; commas inside brackets stay (``[64,64],[128,128]``)."""
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "[{("
        depth -= ch in "]})"
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return out


def parse_grid(items: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``["ppo.learning_rate=1e-4,3e-4", ...]`` -> ``[("ppo.learning_rate", ["1e-4", "3e-4"]), ...]``
    (the values as written: they become ``--set`` assignments and configuration labels)."""
    grid: list[tuple[str, list[str]]] = []
    for item in items:
        key, eq, rest = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ConfigError(f"--grid {item!r}: expected KEY=V1,V2,...")
        if key == "seed":
            raise ConfigError("--grid seed=...: the seeds come from --seeds (and the config's seed)")
        if any(k == key for k, _ in grid):
            raise ConfigError(f"--grid {key}: given twice")
        values = _split_values(rest)
        if any(v == "" for v in values):
            raise ConfigError(f"--grid {item!r}: empty value")
        if len(set(values)) != len(values):
            raise ConfigError(f"--grid {item!r}: repeated value")
        grid.append((key, values))
    return grid


def _label(assignments: Sequence[tuple[str, str]]) -> str:
    if not assignments:
        return "base"
    text = ",".join(f"{k}={v}" for k, v in assignments)
    return re.sub(r"[^A-Za-z0-9._=,+-]", "_", text)  # a folder name on every filesystem


def configurations(grid: Sequence[tuple[str, Sequence[str]]]) -> list[tuple[str, list[str]]]:
    """The grid's Cartesian product as ``(label, ["key=value", ...])``, first key slowest."""
    out, taken = [], set()
    keys = [k for k, _ in grid]
    for combo in itertools.product(*[vals for _, vals in grid]):
        pairs = list(zip(keys, combo))
        label, i = _label(pairs), 2
        while label in taken:  # two values that sanitise alike
            label, i = f"{_label(pairs)}#{i}", i + 1
        taken.add(label)
        out.append((label, [f"{k}={v}" for k, v in pairs]))
    return out


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One training run of the sweep (plain data: it travels to the Ray trial as its config)."""

    label: str                  # the configuration
    overrides: tuple[str, ...]  # --set assignments: the sweep's --set, then the configuration's
    seed: int
    run_dir: str                # absolute: a Ray trial runs in a working folder of its own
    log: str

    @property
    def name(self) -> str:
        return f"{self.label}/seed{self.seed}"

    @property
    def outcome_file(self) -> pathlib.Path:  # what run_trial says, beside its log
        return pathlib.Path(self.log).with_suffix(".outcome.json")


def plan_trials(out: pathlib.Path, sets: Sequence[str], configs: Sequence[tuple[str, Sequence[str]]],
                seeds: Sequence[int]) -> list[TrialSpec]:
    out = out.resolve()
    return [TrialSpec(label, tuple(sets) + tuple(assign), seed, str(out / "trials" / label / f"seed{seed}"),
                      str(out / "logs" / label / f"seed{seed}.log"))
            for label, assign in configs for seed in seeds]


def trial_state(run_dir: str | os.PathLike) -> str:
    """``"finished"`` (model.zip written and the last evaluation at the config's total_timesteps:
    train writes model.zip last), ``"unfinished"`` (a run was started: resume it) or ``"new"``."""
    paths = cfgmod.RunPaths(pathlib.Path(run_dir))
    if not paths.has_run():
        return "new"
    if paths.model.is_file() and paths.config.is_file():
        try:
            total = int(load_yaml(paths.config).get("total_timesteps", 0))
        except (ConfigError, TypeError, ValueError):
            return "unfinished"
        history = cfgmod.read_json(paths.evaluations_json)
        if isinstance(history, list) and history and int(history[-1].get("timesteps", -1)) >= total:
            return "finished"
    return "unfinished"


# ---- the eval sets -------------------------------------------------------------------------------


def load_eval_sets(path: str | os.PathLike) -> list[tuple[str, dict[str, Any]]]:
    """``--eval-envs FILE.yaml``: a mapping ``name -> env_kwargs overrides`` as
    ``[(name, overrides), ...]`` in the file's order (dotted keys nested, ``1e-4`` a number).  The
    overrides are deep-merged over a trial's env_kwargs (:func:`eval_env_kwargs`); a value ``null``
    replaces the trial's (``randomize: null``: no domain randomisation).  A file that is not such a
    mapping is a ConfigError naming the set; the envs themselves are checked by
    :func:`validate_eval_sets`."""
    where = f"--eval-envs {path}"
    try:
        data = load_yaml(path)
    except ConfigError as exc:
        raise ConfigError(f"--eval-envs: {exc}") from None
    if not data:
        raise ConfigError(f"{where}: no eval sets (expected a mapping: name -> env_kwargs overrides)")
    out = []
    for name, overrides in data.items():
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"{where}: eval set name {name!r}: expected a non-empty string")
        if not isinstance(overrides, Mapping):
            raise ConfigError(f"{where} [{name}]: expected a mapping of env_kwargs overrides ({{}}: the trial's "
                              f"own env), got {overrides!r}")
        try:
            nested = cfgmod.plain_data(cfgmod.nest_dotted(cfgmod.yaml_numbers(dict(overrides))))
            json.dumps(nested, allow_nan=False)  # it keys the evaluation cache
        except ConfigError as exc:
            raise ConfigError(f"{where} [{name}]: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where} [{name}]: not plain data (numbers, strings, lists, mappings): {exc}") from None
        out.append((name, nested))
    return out


def eval_env_kwargs(env_kwargs: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A trial's env_kwargs with an eval set's overrides deep-merged over them."""
    return cfgmod.deep_merge(cfgmod.plain_data(dict(env_kwargs)), overrides)


def _configuration_envs(configs: Sequence[tuple[str, Sequence[str]]], config: str,
                        sets: Sequence[str]) -> dict[str, Optional[dict[str, Any]]]:
    """Per configuration ``{"env_id", "env_kwargs", "spaces"}`` of its training env, or None where
    its config or env is invalid (its trials fail and say why)."""
    out: dict[str, Optional[dict[str, Any]]] = {}
    for label, assign in configs:
        try:
            cfg, _ = cfgmod.load_run_config(config, parse_assignments(list(sets) + list(assign)))
            spaces = cfgmod.validate_env(cfg.env_id, cfg.env_kwargs)
        except ConfigError:
            out[label] = None
            continue
        out[label] = {"env_id": cfg.env_id, "env_kwargs": cfg.to_dict()["env_kwargs"], "spaces": spaces}
    return out


def validate_eval_sets(eval_sets: Sequence[tuple[str, Mapping[str, Any]]],
                       envs: Mapping[str, Optional[Mapping[str, Any]]], source: str = "") -> None:
    """Build every eval set's env over every configuration's training env (``envs`` of
    :func:`_configuration_envs`) once: a bad key or value, or an env whose observation or action
    shape is not the training env's (a trained policy could not run on it), is a ConfigError
    naming the set (and the configuration, in a grid)."""
    for name, overrides in eval_sets:
        if not overrides:
            continue  # the training env itself
        for label, env in envs.items():
            if env is None:
                continue
            where = f"--eval-envs{' ' + source if source else ''} [{name}]" + (
                f" (configuration {label})" if len(envs) > 1 else "")
            try:
                obs, act = cfgmod.validate_env(env["env_id"], eval_env_kwargs(env["env_kwargs"], overrides))
            except ConfigError as exc:
                raise ConfigError(f"{where}: {exc}") from None
            obs0, act0 = env["spaces"]
            if obs.shape != obs0.shape or act.shape != act0.shape:
                raise ConfigError(f"{where}: observations {obs.shape} and actions {act.shape}, the training env's "
                                  f"are {obs0.shape} and {act0.shape}: a trained policy cannot run on it")
