"""One sweep trial: trained with ``prosthesis train``'s own code in a Ray Tune trial, evaluated on
the eval sets (cached in its run folder), and its outcome read back (:mod:`prosthesis_agents.sweep`)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import os
import pathlib
import signal
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from typing import Any, Optional

from prosthesis_env.config import ConfigError

from . import config as cfgmod
from .sweep_plan import DEFAULT_EVAL_SETS, DID_NOT_FINISH, EVALUATION_FILE, TrialSpec, eval_env_kwargs, trial_state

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
