"""``prosthesis sweep``: PPO over seeds and a grid of config values on Ray Tune, reported with the
IQM and 95 % stratified-bootstrap intervals over seeds beside the classical controllers.

Examples::

    prosthesis sweep --config configs/envs/drop.yaml --seeds 5 --out runs/sweep-drop
    prosthesis sweep --config configs/envs/walk_result.yaml --seeds 5 \\
        --grid ppo.learning_rate=1e-4,3e-4 --grid env_kwargs.deceleration_weight=0.5,1.0
    prosthesis sweep ... --out runs/sweep-drop --resume          # continue an interrupted sweep
    prosthesis sweep ... --out runs/sweep-drop --report          # its figures so far, training nothing
    prosthesis sweep --config configs/envs/walk_headline.yaml --seeds 5 \\
        --eval-envs configs/eval/heldout.yaml                   # on the default and held-out patients
    prosthesis sweep ... --address HEAD:6379 --cpus-per-trial 4  # on a Ray cluster

Every trial is an ordinary ``prosthesis train`` run folder, ``DIR/trials/<configuration>/seed<k>/``,
trained in-process in a Ray trial by :func:`prosthesis_agents.train.run` (the same code, checkpoints
and ``--resume`` as the command), so ``prosthesis evaluate`` loads it.  ``--resume`` skips the
finished trials (``model.zip`` written and the last evaluation at ``total_timesteps``) and resumes
the others from their checkpoints; ``--report`` trains nothing and summarises the finished trials
(the others listed as not finished).  A trial that fails (an invalid config value, a crash) is
listed with its error in the table and ``summary.json`` and the exit status is 1.

At the end every finished trial and the classical controllers (:mod:`prosthesis_agents.baselines`:
constant and fsm where the env has them) run through :func:`prosthesis_agents.evaluate.run_episodes`
on the same episode seeds (``--eval-seed``, ``--episodes``), on each eval set: without
``--eval-envs`` one, ``train``, the trial's own env; with ``--eval-envs FILE.yaml`` the file's
sets, ``name: {env_kwargs overrides}`` deep-merged over each trial's env_kwargs (``randomize:
null``: no domain randomisation; :func:`load_eval_sets`), every one built over every
configuration's env before anything trains (:func:`validate_eval_sets`).  Per configuration and
eval set, each quantity of :data:`SWEEP_METRICS` is averaged over a trial's episodes, then the IQM
and its interval over the seeds come from :mod:`prosthesis_agents.stats`.  Written to ``DIR``:

======================  ===========================================================================
``summary.json``        the request and the eval sets; per configuration its trials (status,
                        error, values per eval set) and per eval set the IQM / CI of every
                        metric; per eval set the controllers' values (strict JSON)
``training_curves.png`` evaluation return against env steps, mean and ± sd band over the seeds
``trials/``             the run folders (each with ``sweep_evaluation.json``, the final evaluation
                        per eval set, keyed by its overrides: a changed set is evaluated again)
``logs/``               each trial's training output and outcome; ``ray/`` Ray Tune's records
======================  ===========================================================================

The table has one block per eval set, headed by its name and overrides.  The cluster set-up
(``ray start``, shared storage) is in the README's "Sweeps" and ``docs/sweeps.md``.  Ray is
imported only when the command runs (extra ``sweep``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import itertools
import json
import logging
import os
import pathlib
import re
import shlex
import signal
import sys
import textwrap
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from typing import Any, Optional

from prosthesis_env.config import ConfigError

from . import config as cfgmod
from .episodes import format_number  # the numbers as evaluate's table writes them
from .run_config import load_yaml
from .run_config import parse_overrides as parse_assignments
from .stats import interval_estimate

__all__ = [
    "SWEEP_METRICS",
    "TRAIN_SET",
    "TrialSpec",
    "load_eval_sets",
    "eval_env_kwargs",
    "validate_eval_sets",
    "parse_grid",
    "configurations",
    "plan_trials",
    "trial_state",
    "trial_outcome",
    "run_trial",
    "evaluate_trial",
    "trial_values",
    "summarize_sweep",
    "format_sweep_table",
    "plot_training_curves",
    "add_cli",
    "run",
]

#: (key in summary.json, table heading, where it is in a :func:`prosthesis_agents.evaluate.summarize`
#: result).  The stump deceleration is the walking env's windowed peak after the prosthetic heel
#: strike (``gait_metrics``' ``peak_stump_decel_g_mean``, the 0-200 ms loading window; the drop
#: env's is its landing peak); the stride peak is the walking env's peak over the whole stride
#: (``peak_stump_decel_stride_g_mean``, heel strike to heel strike: what a reward over the whole
#: stride penalises; the drop env has none).
SWEEP_METRICS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("return", "return", ("return",)),
    ("peak_stump_decel_g", "stump decel (g)", ("metrics", "peak_stump_decel_g_mean", "peak_stump_decel_g")),
    ("peak_stump_decel_stride_g", "stride peak (g)", ("metrics", "peak_stump_decel_stride_g_mean")),
    ("fall_rate", "falls (rate)", ("failures",)),
    ("step_length_si", "step-length SI", ("metrics", "step_length_si")),
    ("step_time_si", "step-time SI", ("metrics", "step_time_si")),
)

#: The stump measures whose reduction against the constant device, 1 − policy / constant per
#: seed, each configuration reports with its IQM and interval (summary.json's
#: ``reduction_vs_constant``, a line under each table block).
REDUCTION_METRICS = ("peak_stump_decel_g", "peak_stump_decel_stride_g")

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


# ---- one trial -----------------------------------------------------------------------------------


def evaluate_trial(run_dir: str | os.PathLike, episodes: int, seed: int,
                   eval_sets: Optional[Sequence[tuple[str, Mapping[str, Any]]]] = None) -> dict[str, dict[str, Any]]:
    """``{eval set: summarize(...)}``: :func:`~prosthesis_agents.evaluate.summarize` of the run's
    final model on episodes ``seed .. seed + episodes - 1`` of each eval set's env (the run's own
    env_kwargs with the set's overrides merged over them; default: one set ``train``, the run's
    own env), cached in the run folder's ``sweep_evaluation.json``: per set, keyed by the episodes,
    the model file and the set's overrides, so a set is evaluated again only when one of those
    changed."""
    eval_sets = list(eval_sets if eval_sets is not None else DEFAULT_EVAL_SETS)
    paths = cfgmod.RunPaths(pathlib.Path(run_dir))
    stat = paths.model.stat()
    base = {"episodes": episodes, "seed": seed, "model_mtime_ns": stat.st_mtime_ns, "model_size": stat.st_size}
    cache = paths.root / EVALUATION_FILE
    cached = cfgmod.read_json(cache)
    cached = cached if isinstance(cached, dict) else {}
    old = cached.get("sets") if isinstance(cached.get("sets"), dict) else {}
    # a cache of the single-env sweep before eval sets ({"key", "summary"}): its run's own env
    legacy = cached.get("summary") if cached.get("key") == base else None
    entries: dict[str, dict[str, Any]] = {}
    loaded = None
    for name, overrides in eval_sets:
        key = {**base, "overrides": cfgmod.plain_data(dict(overrides))}
        hit = old.get(name)
        if isinstance(hit, dict) and hit.get("key") == key and isinstance(hit.get("summary"), dict):
            summary = hit["summary"]
        elif legacy is not None and not overrides:
            summary = legacy
        else:
            if loaded is None:
                from .policies import load_policy

                loaded = load_policy(paths.root, "final")
            cfg = loaded.config or {}
            summary = _evaluate_policy(cfg["env_id"], eval_env_kwargs(cfg.get("env_kwargs") or {}, overrides),
                                       loaded.policy, episodes, seed)
        entries[name] = {"key": key, "summary": summary}
    if entries != old:
        cfgmod.atomic_write_json(cache, {"sets": entries})
    return {name: entry["summary"] for name, entry in entries.items()}


def _evaluate_policy(env_id: str, env_kwargs: Mapping[str, Any], policy, episodes: int, seed: int,
                     controller: Optional[str] = None) -> dict[str, Any]:
    """``summarize(run_episodes(...))`` on a fresh env (``controller``: the classical one instead)."""
    from .baselines import make_baseline
    from .episodes import run_episodes, summarize

    env = cfgmod.make_env(env_id, env_kwargs)
    try:
        if controller is not None:
            policy = make_baseline(controller, env)
        return summarize(run_episodes(env, policy, episodes, seed, deterministic=True))
    finally:
        env.close()


def run_trial(trial: Mapping[str, Any], config: str, episodes: int, eval_seed: int,
              eval_sets: Optional[Sequence[tuple[str, Mapping[str, Any]]]] = None) -> dict[str, Any]:
    """Train (or resume) one trial with ``prosthesis train``'s own code, then evaluate it on the
    eval sets (:func:`evaluate_trial`).
    Returns ``{"status": "ok"}`` or ``{"status": "failed", "error": "Type: message"}``, also
    written to the trial's ``seed<k>.outcome.json`` beside its log (the driver reads that file, not
    Ray's result, which an interrupted Tune run does not return): nothing raises, so a failure
    reaches the summary.  Output goes to the trial's log file."""
    spec = TrialSpec(**{**trial, "overrides": tuple(trial["overrides"])})
    log = pathlib.Path(spec.log)
    log.parent.mkdir(parents=True, exist_ok=True)
    spec.outcome_file.unlink(missing_ok=True)  # a previous attempt's
    outcome = _train_and_evaluate(spec, log, config, episodes, eval_seed, eval_sets)
    cfgmod.atomic_write_json(spec.outcome_file, outcome)
    return outcome


def _train_and_evaluate(spec: TrialSpec, log: pathlib.Path, config: str, episodes: int, eval_seed: int,
                        eval_sets: Optional[Sequence[tuple[str, Mapping[str, Any]]]]) -> dict[str, Any]:
    from . import train

    with open(log, "a", encoding="utf-8") as fh, contextlib.redirect_stdout(fh), contextlib.redirect_stderr(fh):
        try:
            state = trial_state(spec.run_dir)
            print(f"sweep: trial {spec.name} ({state}) at {time.strftime('%Y-%m-%d %H:%M:%S')}", flush=True)
            if state != "finished":
                args = argparse.Namespace(config=config, overrides=list(spec.overrides), out=spec.run_dir,
                                          resume=state == "unfinished", total_timesteps=None, seed=spec.seed)
                rc = train.run(args)
                if rc != 0:
                    raise RuntimeError(f"prosthesis train exited with status {rc}")
            evaluate_trial(spec.run_dir, episodes, eval_seed, eval_sets)
            return {"status": "ok", "error": ""}
        except Exception as exc:  # noqa: BLE001  (reported, never hidden: the summary lists it)
            traceback.print_exc()
            return {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}


def _shared_config(config: str, episodes: int, eval_seed: int,
                   eval_sets: Sequence[tuple[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """What every Ray trial gets beside its own :class:`TrialSpec` (see :func:`_ray_trainable`)."""
    # the eval sets travel as JSON text: Tune resolves the param space's nested dicts and lists
    return {"config": config, "episodes": episodes, "eval_seed": eval_seed,
            "eval_sets": json.dumps([[name, dict(overrides)] for name, overrides in eval_sets])}


def _ray_trainable(config: dict) -> None:
    from ray import tune

    eval_sets = [(name, overrides) for name, overrides in json.loads(config["eval_sets"])]
    tune.report(run_trial(config["trial"], config["config"], config["episodes"], config["eval_seed"], eval_sets))


def _run_on_ray(pending: Sequence[TrialSpec], config: str, episodes: int, eval_seed: int, out: pathlib.Path,
                address: Optional[str], num_cpus: Optional[int], cpus_per_trial: float,
                eval_sets: Sequence[tuple[str, Mapping[str, Any]]] = DEFAULT_EVAL_SETS,
                stopped: Optional[list[int]] = None) -> dict[str, str]:
    """Run ``pending`` as one Ray Tune grid; ``{trial name: Ray's error}`` for the trials whose
    worker died (the others' outcomes are in their files)."""
    # Tune's progress boxes: the run folders and the table here are the record, so keep the
    # terminal to the sweep's own lines (the legacy reporter is silent at verbose=0)
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    try:
        import ray
        from ray import tune
    except ImportError:
        raise ConfigError("prosthesis sweep needs Ray Tune: pip install 'prosthesis_env[sweep]'") from None

    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
    try:
        with _sigterm_as_sigint(stopped if stopped is not None else []):
            return _fit(tune, pending, config, episodes, eval_seed, out, cpus_per_trial, eval_sets)
    finally:
        if started:
            ray.shutdown()


def _fit(tune, pending, config, episodes, eval_seed, out, cpus_per_trial, eval_sets) -> dict[str, str]:
    """The Tune grid of :func:`_run_on_ray`, run: ``{trial name: Ray's error}``."""
    trainable = tune.with_resources(_ray_trainable, {"cpu": cpus_per_trial})
    param_space = {"trial": tune.grid_search([dataclasses.asdict(s) for s in pending]),
                   **_shared_config(config, episodes, eval_seed, eval_sets)}
    tuner = tune.Tuner(
        trainable,
        param_space=param_space,
        tune_config=tune.TuneConfig(
            trial_name_creator=lambda t: f"{t.config['trial']['label']}-seed{t.config['trial']['seed']}",
            trial_dirname_creator=lambda t: f"trial_{t.trial_id}"),
        run_config=tune.RunConfig(name=f"sweep-{time.strftime('%Y%m%d-%H%M%S')}",
                                  storage_path=str((out / "ray").resolve()), verbose=0,
                                  failure_config=tune.FailureConfig(max_failures=0)),
    )
    errors: dict[str, str] = {}
    for result in tuner.fit():
        if result.error is not None:  # the worker died (killed, out of memory)
            t = result.config["trial"]
            lines = str(result.error).strip().splitlines()
            errors[f"{t['label']}/seed{t['seed']}"] = f"{type(result.error).__name__}: {lines[-1] if lines else ''}"
    return errors


# ---- aggregation ---------------------------------------------------------------------------------


def trial_outcome(spec: TrialSpec, ray_errors: Mapping[str, str], episodes: int, eval_seed: int,
                  eval_sets: Optional[Sequence[tuple[str, Mapping[str, Any]]]] = None,
                  ) -> tuple[dict[str, str], dict[str, Any]]:
    """``({"status", "error"}, {eval set: evaluation summary} or {})`` of a trial after the Ray
    run: finished (the run folder says so) and evaluated is ok; else the error its outcome file or
    Ray gave, or "did not finish" (an interrupted sweep)."""
    if trial_state(spec.run_dir) == "finished":
        try:  # cached by the trial (or by an earlier sweep), else computed now
            return {"status": "ok", "error": ""}, evaluate_trial(spec.run_dir, episodes, eval_seed, eval_sets)
        except Exception as exc:  # noqa: BLE001
            return {"status": "failed", "error": f"evaluation: {type(exc).__name__}: {exc}"}, {}
    said = cfgmod.read_json(spec.outcome_file)
    if isinstance(said, dict) and said.get("status") == "failed":
        return {"status": "failed", "error": str(said.get("error"))}, {}
    if spec.name in ray_errors:
        return {"status": "failed", "error": ray_errors[spec.name]}, {}
    return {"status": "failed", "error": DID_NOT_FINISH}, {}


def trial_values(summary: Mapping[str, Any]) -> dict[str, Optional[float]]:
    """The :data:`SWEEP_METRICS` of one ``summarize`` result (episode means; None where absent)."""
    out: dict[str, Optional[float]] = {}
    for key, _, where in SWEEP_METRICS:
        if where[0] == "return":
            out[key] = summary["return"]["mean"]
        elif where[0] == "failures":
            out[key] = summary["failures"]["rate"]
        else:
            found = next((summary["metrics"][k] for k in where[1:] if k in summary.get("metrics", {})), None)
            out[key] = found["mean"] if found else None
    return out


def _constant_row(rows: Sequence[Mapping[str, Any]], label: str) -> Optional[Mapping[str, Any]]:
    """The constant device's row of an eval set on configuration ``label``'s env, if any."""
    for c in rows:
        if c.get("controller") == "constant" and label in c.get("configurations", [label]):
            return c
    return None


def _reductions(ok: Sequence[Mapping[str, Any]], name: str, ref: Optional[Mapping[str, Any]],
                reps: int) -> dict[str, Any]:
    """Per :data:`REDUCTION_METRICS` key, the IQM and CI over seeds of 1 − trial / constant."""
    out: dict[str, Any] = {}
    for key in REDUCTION_METRICS:
        k = (ref or {}).get("values", {}).get(key)
        if not k:
            continue
        vals = [(t["values"].get(name) or {}).get(key) for t in ok]
        out[key] = interval_estimate([None if v is None else 1.0 - v / k for v in vals], reps=reps)
    return out


def summarize_sweep(request: Mapping[str, Any], trials: Sequence[Mapping[str, Any]],
                    controllers: Mapping[str, Sequence[Mapping[str, Any]]], reps: int = 50_000,
                    eval_sets: Optional[Sequence[tuple[str, Mapping[str, Any]]]] = None) -> dict[str, Any]:
    """``summary.json``: ``trials`` are ``{"label", "seed", "run_dir", "status", "error",
    "values"}`` in configuration order, ``values`` ``{eval set: {metric: value}}``; ``controllers``
    ``{eval set: [rows]}``.  Per configuration and eval set, the IQM and CI over its ok trials."""
    eval_sets = list(eval_sets if eval_sets is not None else DEFAULT_EVAL_SETS)
    labels: list[str] = []
    for t in trials:
        if t["label"] not in labels:
            labels.append(t["label"])
    confs = []
    for label in labels:
        ts = [t for t in trials if t["label"] == label]
        ok = [t for t in ts if t["status"] == "ok"]
        confs.append({
            "label": label,
            "overrides": list(ts[0].get("overrides", [])),
            "seeds": [t["seed"] for t in ts],
            "finished": len(ok),
            "failed": len(ts) - len(ok),
            "aggregate": {name: {key: interval_estimate([(t["values"].get(name) or {}).get(key) for t in ok], reps=reps)
                                 for key, _, _ in SWEEP_METRICS}
                          for name, _ in eval_sets},
            "reduction_vs_constant": {name: _reductions(ok, name, _constant_row(controllers.get(name, []), label),
                                                        reps)
                                      for name, _ in eval_sets},
            "trials": [dict(t) for t in ts],
        })
    return {
        "request": dict(request),
        "metrics": {key: heading for key, heading, _ in SWEEP_METRICS},
        "statistics": "per trial: the mean over the evaluation episodes; per configuration: the IQM over "
                      "seeds (25 % trimmed mean) and its 95 % percentile stratified-bootstrap interval "
                      f"({reps} resamples), as rliable computes them",
        "eval_sets": [{"name": name, "overrides": dict(overrides)} for name, overrides in eval_sets],
        "configurations": confs,
        "controllers": {name: [dict(c) for c in controllers.get(name, [])] for name, _ in eval_sets},
        "failed_trials": [{"trial": f"{t['label']}/seed{t['seed']}", "error": t["error"]}
                          for t in trials if t["status"] != "ok"],
    }


def rebaseline(summary: Mapping[str, Any], reps: int = 50_000) -> dict[str, Any]:
    """``summary`` (a ``summary.json``) with its classical controllers evaluated again on their
    rows' own envs and episode seeds (the trials' values are kept: their policies did not change),
    and every aggregate and reduction recomputed: for when a baseline is corrected after a sweep
    whose run folders are gone (``scripts/rebaseline_sweep.py``)."""
    req = summary["request"]
    eval_sets = [(e["name"], e["overrides"]) for e in summary["eval_sets"]]
    controllers: dict[str, list[dict[str, Any]]] = {}
    for set_name, rows in summary["controllers"].items():
        controllers[set_name] = [
            {**row, "values": trial_values(_evaluate_policy(row["env_id"], row["env_kwargs"], None, req["episodes"],
                                                            req["eval_seed"], controller=row["controller"]))}
            for row in rows]
    trials = [t for c in summary["configurations"] for t in c["trials"]]
    return summarize_sweep(req, trials, controllers, reps=reps, eval_sets=eval_sets)


def describe_eval_set(name: str, overrides: Mapping[str, Any]) -> str:
    """The table's heading of an eval set: its name and its overrides as ``--set`` assignments."""
    if not overrides:
        return f"eval set {name}: the trial's own training env"
    text = " ".join(f"{k}={json.dumps(v)}" for k, v in cfgmod.dotted_leaves(overrides, keep_empty=True).items())
    return f"eval set {name}: the trial's env with {text}"


def format_sweep_table(summary: Mapping[str, Any]) -> str:
    """One block per eval set, headed by its name and overrides; rows: configurations (IQM [95 %
    CI] over seeds), then the classical controllers.  Failed trials listed below."""
    heads = ["configuration", "seeds ok"] + [h for _, h, _ in SWEEP_METRICS]
    blocks = []
    for es in summary["eval_sets"]:
        name, rows = es["name"], []
        for c in summary["configurations"]:
            cells = [c["label"], f"{c['finished']}/{c['finished'] + c['failed']}"]
            for key, _, _ in SWEEP_METRICS:
                a = c["aggregate"][name][key]
                cells.append("-" if a["iqm"] is None else
                             f"{format_number(a['iqm'])} [{format_number(a['ci_low'], like=a['iqm'])}, "
                             f"{format_number(a['ci_high'], like=a['iqm'])}]")
            rows.append(cells)
        ctls = summary["controllers"].get(name, [])
        for ctl in ctls:
            values = [format_number(ctl["values"].get(k)) for k, _, _ in SWEEP_METRICS]
            rows.append([f"{ctl['name']} (classical)", "-"] + values)
        blocks.append((es, rows, ctls))
    widths = [max([len(h)] + [len(r[i]) for _, rows, _ in blocks for r in rows]) for i, h in enumerate(heads)]
    req = summary["request"]
    lines = [f"sweep {req.get('config')}: {req.get('episodes')} evaluation episodes per policy, seeds "
             f"{req.get('eval_seed')}..{req.get('eval_seed', 0) + req.get('episodes', 1) - 1}; IQM [95 % "
             "stratified-bootstrap CI] over training seeds; classical controllers: the mean over the episodes"]
    for i, (es, rows, ctls) in enumerate(blocks):
        lines += [""] * (i > 0) + [describe_eval_set(es["name"], es["overrides"]),
                  "  ".join(h.ljust(w) for h, w in zip(heads, widths)),
                  "  ".join("-" * w for w in widths)]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
        for c in summary["configurations"]:
            red = (c.get("reduction_vs_constant") or {}).get(es["name"]) or {}
            parts = [f"{heading} {-100 * a['iqm']:+.1f} % [{-100 * a['ci_high']:+.1f}, {-100 * a['ci_low']:+.1f}]"
                     for key, heading, _ in SWEEP_METRICS if (a := red.get(key)) and a["iqm"] is not None]
            if parts:
                lines.append(f"  {c['label']} against the constant device (IQM [CI] over seeds): " + "; ".join(parts))
        for ctl in ctls:
            if ctl["name"] != ctl["controller"]:  # several envs (a grid over env_kwargs): which is which
                lines.append(f"  {ctl['name']}: on the env of {', '.join(ctl['configurations'])}")
    failed = summary["failed_trials"]
    if failed:
        lines.append(f"FAILED trials ({len(failed)}):")
        lines += [f"  {f['trial']}: {f['error']}" for f in failed]
    return "\n".join(lines)


def plot_training_curves(path: pathlib.Path, curves: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
                         baselines: Optional[Mapping[str, float]] = None, title: str = "") -> None:
    """Evaluation mean return against env steps per configuration: the mean over its seeds and a
    ± sd band, each seed's history interpolated onto the union of their steps (where all have one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for label, histories in curves.items():
        hs = [h for h in histories if h]
        if not hs:
            continue
        xs = [np.array([r["timesteps"] for r in h], float) for h in hs]
        ys = [np.array([r["mean_return"] for r in h], float) for h in hs]
        grid = np.unique(np.concatenate(xs))
        grid = grid[(grid >= max(x[0] for x in xs)) & (grid <= min(x[-1] for x in xs))]
        if grid.size == 0:
            continue
        v = np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys)])
        m = v.mean(axis=0)
        s = v.std(axis=0, ddof=1) if len(hs) > 1 else np.zeros_like(m)
        (line,) = ax.plot(grid, m, "o-", ms=3, label=f"{label} ({len(hs)} seeds)")
        ax.fill_between(grid, m - s, m + s, alpha=0.15, color=line.get_color())
    for name, value in (baselines or {}).items():
        if value is not None:
            ax.axhline(value, ls="--", lw=1, color="gray")
            # the sweep's final-evaluation episodes, not each run's periodic ones: a reference level
            ax.annotate(f"{name} (classical, final-evaluation episodes)", (ax.get_xlim()[0], value),
                        fontsize="small", va="bottom", color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation mean return")
    ax.set_title(title or "training curves: mean ± sd over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    cfgmod.atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)


# ---- the command ---------------------------------------------------------------------------------


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="train over seeds and a config grid on Ray Tune; IQM and bootstrap CIs beside the classical controllers",
        description=textwrap.fill(
            "Train PPO for every combination of --grid values and every seed (--seeds) on Ray Tune "
            "(local Ray, or a cluster with --address), each trial an ordinary run folder under "
            "OUT/trials/; then evaluate every trial and the classical controllers on the same episode "
            "seeds and write OUT/summary.json (per configuration the IQM and 95 % stratified-bootstrap "
            "CI over seeds of the return, stump deceleration, falls and step SIs), a table and "
            "OUT/training_curves.png. --resume skips finished trials and resumes the others from their "
            "checkpoints; --report trains nothing and summarises the trials that finished. Exit status 1 "
            "when a trial failed (or, with --report, did not finish), 2 on a usage error."
        ),
        epilog="example: prosthesis sweep --config configs/envs/drop.yaml --seeds 5 --grid ppo.learning_rate=1e-4,3e-4",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--config", required=True, metavar="FILE.yaml", help="the run config (configs/envs/*.yaml)")
    p.add_argument("--seeds", type=int, default=5, metavar="N",
                   help="training seeds per configuration: the config's seed, +1, ... (default 5)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                   help="a config key and its values (repeatable; the product is swept): ppo.learning_rate=1e-4,3e-4")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key for every trial (repeatable), as prosthesis train --set")
    p.add_argument("--out", default=None, metavar="DIR", help="sweep folder (default runs/sweep-<config name>)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: finished trials skipped, the others resumed")
    p.add_argument("--report", action="store_true",
                   help="train nothing: summarise the trials in --out that finished (the others are "
                        "listed as not finished), e.g. of a sweep stopped early")
    p.add_argument("--address", default=None, metavar="HOST:PORT",
                   help="join this Ray cluster (ray start --head on it); default: a local Ray")
    p.add_argument("--num-cpus", type=int, default=None, metavar="N",
                   help="CPUs of the local Ray (default: all); ignored with --address")
    p.add_argument("--cpus-per-trial", type=float, default=1.0, metavar="N",
                   help="CPUs Ray reserves per trial (default 1; the config's n_envs uses one each)")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes per policy (default 20)")
    p.add_argument("--eval-seed", type=int, default=0,
                   help="evaluation episode i resets with eval-seed + i, as prosthesis evaluate --seed (default 0)")
    p.add_argument("--eval-envs", default=None, metavar="FILE.yaml",
                   help="evaluate on these named envs instead of each trial's own: a YAML mapping name -> "
                        "env_kwargs overrides, deep-merged over the trial's env_kwargs (randomize: null: no "
                        "domain randomisation; train: {} keeps the trial's own env), e.g. configs/eval/heldout.yaml")
    p.add_argument("--bootstrap-reps", type=int, default=50_000, metavar="N",
                   help="bootstrap resamples of each interval (default 50000, rliable's)")
    p.set_defaults(func=run)


def _controller_rows(envs: Mapping[str, Optional[Mapping[str, Any]]],
                     eval_sets: Sequence[tuple[str, Mapping[str, Any]]], episodes: int,
                     seed: int) -> dict[str, list[dict[str, Any]]]:
    """Per eval set, the classical controllers on each distinct env of the configurations (their
    training env, ``envs`` of :func:`_configuration_envs`, with the set's overrides; a grid over
    ``env_kwargs`` changes the reward and so their return), same episodes as the trials."""
    from .baselines import available_baselines

    out: dict[str, list[dict[str, Any]]] = {}
    for set_name, overrides in eval_sets:
        distinct: dict[str, dict[str, Any]] = {}
        for label, env in envs.items():
            if env is None:
                continue  # its trials fail and say why
            e = {"env_id": env["env_id"], "env_kwargs": eval_env_kwargs(env["env_kwargs"], overrides)}
            row = distinct.setdefault(json.dumps(e, sort_keys=True), {**e, "configurations": []})
            row["configurations"].append(label)
        rows = []
        for i, env in enumerate(distinct.values()):
            probe = cfgmod.make_env(env["env_id"], env["env_kwargs"])
            try:
                names = available_baselines(probe)
            finally:
                probe.close()
            for name in names:
                summary = _evaluate_policy(env["env_id"], env["env_kwargs"], None, episodes, seed, controller=name)
                rows.append({"name": name if len(distinct) == 1 else f"{name} [env {i + 1}]", "controller": name,
                             "eval_set": set_name, **env, "values": trial_values(summary)})
        out[set_name] = rows
    return out


def _resume_command(args: argparse.Namespace, out: pathlib.Path) -> str:
    """The command line that continues this sweep (shell-quoted)."""
    parts = ["prosthesis", "sweep", "--config", str(args.config), "--seeds", str(args.seeds)]
    for g in args.grid:
        parts += ["--grid", g]
    for o in args.overrides:
        parts += ["--set", o]
    parts += ["--out", str(out)]
    for option, value, default in (("--episodes", args.episodes, 20), ("--eval-seed", args.eval_seed, 0),
                                   ("--eval-envs", getattr(args, "eval_envs", None), None),
                                   ("--address", args.address, None), ("--num-cpus", args.num_cpus, None),
                                   ("--cpus-per-trial", args.cpus_per_trial, 1.0)):
        if value != default:
            parts += [option, str(value)]
    return shlex.join(parts + ["--resume"])


@contextlib.contextmanager
def _sigterm_as_sigint(stopped: list[int]):
    """Within the block SIGTERM stops the sweep as Ctrl-C does (Ray Tune stops its trials; without
    this, SIGTERM kills the driver with Ray's crash dump: ``ray.init`` installs its own handler, so
    this is entered after it).  ``stopped`` gets the signal."""
    if threading.current_thread() is not threading.main_thread():
        yield stopped
        return

    def on_term(signum, frame):
        if not stopped:
            stopped.append(signum)
            signal.raise_signal(signal.SIGINT)  # Tune's own handler, else Python's KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield stopped
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise ConfigError(f"--seeds: must be >= 1, got {args.seeds}")
    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if not args.cpus_per_trial > 0:  # NaN too
        raise ConfigError(f"--cpus-per-trial: must be > 0, got {args.cpus_per_trial}")
    if args.bootstrap_reps < 1:
        raise ConfigError(f"--bootstrap-reps: must be >= 1, got {args.bootstrap_reps}")
    if args.num_cpus is not None and args.num_cpus < 1:
        raise ConfigError(f"--num-cpus: must be >= 1, got {args.num_cpus}")
    if not 0 <= args.eval_seed < cfgmod.SEED_LIMIT - args.episodes:
        raise ConfigError(f"--eval-seed: must be in [0, 2**32 - --episodes), got {args.eval_seed}")
    config = str(pathlib.Path(args.config).resolve())
    base, _ = cfgmod.load_run_config(config, parse_assignments(args.overrides))  # a bad base is a usage error
    cfgmod.validate_env(base.env_id, base.env_kwargs)
    grid = parse_grid(args.grid)
    configs = configurations(grid)
    eval_envs = getattr(args, "eval_envs", None)
    eval_sets = load_eval_sets(eval_envs) if eval_envs else list(DEFAULT_EVAL_SETS)
    envs = _configuration_envs(configs, config, args.overrides)
    if eval_envs:  # every set over every configuration's env, before anything trains
        validate_eval_sets(eval_sets, envs, eval_envs)
    out = pathlib.Path(args.out or f"runs/sweep-{pathlib.Path(config).stem}").resolve()
    if not getattr(args, "report", False):
        cfgmod.check_writable_folder("--out", out)  # before Ray starts
    if base.seed + args.seeds > cfgmod.SEED_LIMIT:
        raise ConfigError(f"--seeds: the trials' seeds {base.seed}..{base.seed + args.seeds - 1} must be < 2**32 "
                          "(the config's seed, +1, ...)")
    seeds = [base.seed + k for k in range(args.seeds)]
    specs = plan_trials(out, args.overrides, configs, seeds)
    states = {s.name: trial_state(s.run_dir) for s in specs}
    report = bool(getattr(args, "report", False))
    if report and all(v == "new" for v in states.values()):
        raise ConfigError(f"--report: {out} holds no trial of this sweep (same --config, --grid, --set, --seeds?)")
    if not (args.resume or report) and any(v != "new" for v in states.values()):
        raise ConfigError(f"--out: {out} already holds trials of a sweep; continue it with --resume "
                          "or choose another --out")
    pending = [s for s in specs if states[s.name] != "finished"]
    print(f"sweep: {len(configs)} configuration(s) x {len(seeds)} seed(s) = {len(specs)} trials of {base.env_id}"
          f" in {out}" + (f"; {len(specs) - len(pending)} finished (skipped)" if len(pending) < len(specs) else "")
          + (f"; {sum(states[s.name] == 'unfinished' for s in pending)} to resume" if args.resume else ""),
          flush=True)
    if eval_envs:
        print(f"sweep: evaluated on {len(eval_sets)} eval set(s) of {eval_envs}: {', '.join(n for n, _ in eval_sets)}",
              flush=True)

    ray_errors: dict[str, str] = {}
    again = _resume_command(args, out)
    if pending and not report:
        t0 = time.time()
        stopped: list[int] = []
        try:
            ray_errors = _run_on_ray(pending, config, args.episodes, args.eval_seed, out, args.address,
                                     args.num_cpus, args.cpus_per_trial, eval_sets, stopped=stopped)
        except KeyboardInterrupt:
            stopped.append(signal.SIGINT)
        if stopped:  # Tune stopped the trials; their run folders hold their last checkpoints
            print(f"sweep: interrupted; its trials stopped at their last checkpoints; continue with: {again}",
                  file=sys.stderr, flush=True)
            return 130
        print(f"sweep: {len(pending)} trial(s) ran in {time.time() - t0:.0f} s (logs: {out / 'logs'})", flush=True)

    trials, curves = [], {}
    for s in specs:
        outcome, evaluation = trial_outcome(s, ray_errors, args.episodes, args.eval_seed, eval_sets)
        values = {name: trial_values(summary) for name, summary in evaluation.items()}
        history = cfgmod.read_json(cfgmod.RunPaths(pathlib.Path(s.run_dir)).evaluations_json)
        curves.setdefault(s.label, []).append(history if outcome["status"] == "ok" and history else [])
        trials.append({"label": s.label, "overrides": list(s.overrides), "seed": s.seed, "run_dir": s.run_dir,
                       "status": outcome["status"], "error": outcome["error"], "values": values})

    controllers = _controller_rows(envs, eval_sets, args.episodes, args.eval_seed)
    request = {"config": config, "env_id": base.env_id, "seeds": seeds, "grid": [[k, v] for k, v in grid],
               "set": list(args.overrides), "episodes": args.episodes, "eval_seed": args.eval_seed,
               "eval_envs": str(pathlib.Path(eval_envs).resolve()) if eval_envs else None,
               "address": args.address, "cpus_per_trial": args.cpus_per_trial,
               "written": time.strftime("%Y-%m-%d %H:%M:%S")}
    summary = summarize_sweep(request, trials, controllers, reps=args.bootstrap_reps, eval_sets=eval_sets)
    cfgmod.atomic_write_json(out / "summary.json", summary)
    # the curves are the runs' periodic evaluations on their training env: the controllers' lines
    # come from an eval set without overrides (that env), when there is one
    own = next((name for name, overrides in eval_sets if not overrides), None)
    ref = controllers.get(own, []) if own is not None else []
    one_env = len({json.dumps(c["env_kwargs"], sort_keys=True) for c in ref}) <= 1
    plot_training_curves(out / "training_curves.png", curves,
                         {c["name"]: c["values"]["return"] for c in ref} if one_env else None,
                         title=f"{base.env_id}: evaluation return, mean ± sd over seeds")
    print(format_sweep_table(summary))
    print(f"summary: {out / 'summary.json'}; curves: {out / 'training_curves.png'}", flush=True)
    n_failed = len(summary["failed_trials"])
    if n_failed:
        print(f"sweep: {n_failed} of {len(specs)} trial(s) failed (listed above)", file=sys.stderr)
    return 1 if n_failed else 0
