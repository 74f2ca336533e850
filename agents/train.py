"""``prosthesis train``: PPO (stable-baselines3) on a prosthesis env from a YAML run config.

Examples::

    prosthesis train --config configs/envs/drop.yaml --out runs/quickstart
    prosthesis train --config configs/envs/drop.yaml --set ppo.learning_rate=1e-4 --seed 3
    prosthesis train --out runs/quickstart --resume --total-timesteps 200000   # continue a run

The run config (:class:`prosthesis_agents.config.RunConfig`; PPO hyperparameters from ``configs/ppo.yaml``
keyed by env id, zoo style) drives PPO over ``n_envs`` envs (``SubprocVecEnv``, ``DummyVecEnv``
when 1) wrapped in ``VecNormalize``; evaluation, the best model and rolling checkpoints come from
:class:`prosthesis_agents.callbacks.RunCallback`.  The run folder (``--out``) ends up holding:

==========================  =================================================================
``config.yaml``             the resolved config (a valid ``--config``: reproduces the run)
``command.txt``             every command line that wrote to the run, one per line
``history.json``            one entry per command: time, pid, host, from which step, what changed
``train.lock``              while a trainer runs: its pid, host and start (:mod:`prosthesis_agents.runlock`)
``model.pt``                the final policy as data (``model.zip``: SB3's pickled form of it);
                            ``vecnormalize.npz`` its normalisation statistics (``.pkl``: pickled)
``best_model.pt``           the best periodic evaluation's policy (+ ``best_vecnormalize.npz``,
                            ``best_model.json``, and the pickled ``.zip`` / ``.pkl``)
``checkpoints/``            the last ``keep_checkpoints`` checkpoints + ``latest.json``
``evaluations.json/.csv``   the evaluation history; ``training_curve.png`` its plot
``baselines.json``          the paper's constant controller on the same evaluation episodes
``tensorboard/``            TensorBoard logs (when tensorboard is installed)
==========================  =================================================================

Every file is written atomically; ``--resume`` continues from the newest checkpoint that loads
(model, optimizer, VecNormalize statistics, step counter; ``reset_num_timesteps=False``;
:mod:`prosthesis_agents.checkpoints`: a damaged ``latest.json`` falls back to a scan of the folder),
so a run killed at any moment (even ``kill -9``) loses at most one checkpoint interval.  Only the
data files (``.pt``, ``.npz``: :mod:`prosthesis_agents.safe_format`) are loaded: a run folder runs
no code (docs/run_folders.md); one that holds only pickles needs ``--trust-pickles``.  The seed fixes torch, numpy,
the env seeds (env ``i`` of a run started at step ``s`` is seeded ``seed + s + i``) and the
evaluation episodes.

A run folder changes as a whole or not at all (:func:`run`; README, "Run folders"): the config,
the env and, on ``--resume``, the saved model and statistics are checked before anything is
written, under the folder's lock.  A ``--resume`` may change only
:data:`prosthesis_agents.config.RESUMABLE_KEYS` — ``total_timesteps``, ``eval_freq``,
``eval_episodes``, ``checkpoint_freq``, ``keep_checkpoints``, ``n_envs``, ``start_method``,
``torch_threads``, ``device`` and the optimiser's schedule (``ppo.learning_rate``,
``ppo.lr_schedule``, ``ppo.batch_size``, ``ppo.n_epochs``, ``ppo.clip_range``, ``ppo.ent_coef``,
``ppo.vf_coef``, ``ppo.max_grad_norm``, ``ppo.target_kl``, applied to the loaded model) — and
``env_kwargs`` that keep the env's spaces; those changes are written to ``config.yaml`` and
recorded in ``history.json``.  Any other change is refused naming it, the folder left byte for
byte as it was.  Ctrl-C and SIGTERM stop a run within seconds at exit status 130, its lock
released (:func:`prosthesis_agents.runlock.stop_signals`); a full disk ends it with one line and
exit status 1, the folder consistent.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import multiprocessing
import os
import pathlib
import shlex
import signal
import socket
import sys
import textwrap
import threading
import time
from typing import Any, Optional

from prosthesis_env.config import ConfigError
from prosthesis_env.errors import UsageError

from .checkpoints import ResumePoint, find_resume_point
from .config import (
    RESUMABLE_PPO,
    RunConfig,
    RunPaths,
    atomic_write_json,
    atomic_write_text,
    atomic_write_yaml,
    config_changes,
    field_help,
    load_run_config,
    load_yaml,
    make_env,
    parse_assignments,
    read_json,
    refused_on_resume,
    seed_at,
    validate_env,
)
from .runlock import RunLock, check_stop
from .safe_format import (
    TRUST_FLAG,
    apply_statistics,
    architecture_of_config,
    load_statistics,
    load_weights,
    space_of,
)

__all__ = ["add_cli", "run", "train", "build_vec_env", "ppo_kwargs"]


# ---- the command ---------------------------------------------------------------------------------


def _config_keys_epilog() -> str:
    lines = ["run config keys (YAML; dotted for --set; defaults in brackets):"]
    for name, default, help_ in field_help(RunConfig):
        lines.append(f"  {name} [{default}]")
        lines.extend(textwrap.wrap(help_, width=88, initial_indent="      ", subsequent_indent="      "))
    return "\n".join(lines)


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "train",
        help="train a PPO agent from a run config (configs/envs/*.yaml)",
        description=textwrap.fill(
            "Train PPO (stable-baselines3) on a prosthesis environment. The run config (YAML) gives "
            "the env id and kwargs, the budget, evaluation and checkpoint frequencies, VecNormalize "
            "and PPO settings; PPO hyperparameters default to configs/ppo.yaml's entry for the env id "
            "(else its 'default'). The run folder keeps the final and best models, VecNormalize "
            "statistics, rolling checkpoints, the resolved config, the command line, the evaluation "
            "history and its plot; --resume continues a run from its last complete checkpoint. "
            "Exit status 2 on a configuration error."
        ),
        epilog=_config_keys_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--config", default=None, metavar="FILE.yaml",
                   help="run config (e.g. configs/envs/drop.yaml); with --resume default: the run's config.yaml")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, dotted (repeatable): ppo.learning_rate=1e-4, n_envs=2, "
                        "env_kwargs.alive_weight=0.2")
    p.add_argument("--out", default=None, metavar="RUN_DIR",
                   help="run folder (default runs/<config name>-seed<seed>); must be new unless --resume")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its last complete checkpoint (starts fresh if it has none); "
                        "only the budget, the eval/checkpoint cadence, how it runs and the optimiser's "
                        "schedule may change (README, 'Run folders')")
    p.add_argument("--total-timesteps", type=int, default=None, metavar="N",
                   help="training budget in env steps (overrides total_timesteps; with --resume: the new total)")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="overrides seed")
    p.add_argument(TRUST_FLAG, dest="trust_pickles", action="store_true",
                   help="--resume an older run folder that holds only SB3's pickles (model.zip, vecnormalize.pkl); "
                        "loading a pickle can run any code it carries, so only for a folder you trust "
                        "(docs/run_folders.md); the resumed run writes the safe files")
    p.set_defaults(func=run)


def _command_line(args: argparse.Namespace, out: pathlib.Path) -> str:
    parts = ["prosthesis", "train"]
    if args.config:
        parts += ["--config", str(args.config)]
    for o in args.overrides:
        parts += ["--set", o]
    parts += ["--out", str(out)]
    if args.resume:
        parts.append("--resume")
    if args.total_timesteps is not None:
        parts += ["--total-timesteps", str(args.total_timesteps)]
    if args.seed is not None:
        parts += ["--seed", str(args.seed)]
    return shlex.join(parts)


def _check_resume(cfg: RunConfig, paths: RunPaths, stored: Optional[dict[str, Any]], spaces,
                  point: Optional[ResumePoint]) -> dict[str, tuple[Any, Any]]:
    """Read-only checks of a ``--resume`` against what the run folder holds: the config changes
    allowed (:data:`~prosthesis_agents.config.RESUMABLE_KEYS`), the env's spaces and the network
    against the checkpoint it continues (``point``), VecNormalize on or off and its statistics'
    shape.  Returns the changes (``{key: (old, new)}``); raises ConfigError naming every difference
    that is refused.  Only the safe files are read (no pickle), unless ``point`` is a trusted
    pickle-only checkpoint."""
    changes = config_changes(stored, cfg.to_dict()) if stored is not None else {}
    refused = refused_on_resume(changes)
    if refused:
        raise ConfigError(f"--resume: {paths.root} was trained with other settings; these cannot change on a "
                          f"resume: {'; '.join(refused)} (start a new run with another --out)")
    if point is None:
        return changes
    if point.legacy:
        saved_obs, saved_act, saved_arch = _legacy_saved(point.model_zip)
    else:
        data = load_weights(point.weights)
        saved_obs, saved_act = space_of(data["observation_space"]), space_of(data["action_space"])
        saved_arch = data["architecture"]
    env_changes = [f"{k}: {o!r} -> {n!r}" for k, (o, n) in changes.items() if k.startswith("env_kwargs")]
    because = f" (env_kwargs changed: {'; '.join(env_changes)})" if env_changes else ""
    obs_space, act_space = spaces
    for what, saved, new in (("observation", saved_obs, obs_space), ("action", saved_act, act_space)):
        if saved != new:
            raise ConfigError(f"--resume: {cfg.env_id}'s {what} space is {new}, the saved model "
                              f"{point.name} was trained on {saved}{because}")
    arch = architecture_of_config(cfg.ppo)
    if saved_arch is not None:
        diffs = [f"{k}: saved {saved_arch.get(k)!r}, config {arch.get(k)!r}"
                 for k in sorted(set(arch) | set(saved_arch)) if saved_arch.get(k) != arch.get(k)]
        if diffs:
            raise ConfigError(f"--resume: the saved model {point.name} has another network: {'; '.join(diffs)}")
    has_vn = point.statistics is not None if not point.legacy else point.vecnormalize_pkl is not None
    if has_vn != cfg.vecnormalize.enabled:
        raise ConfigError(f"--resume: vecnormalize.enabled is {str(cfg.vecnormalize.enabled).lower()}, but the "
                          f"saved model {point.name} was trained {'with' if has_vn else 'without'} VecNormalize")
    if has_vn:
        try:
            if point.legacy:
                from .policies import load_vecnormalize

                load_vecnormalize(point.vecnormalize_pkl, obs_space.shape)
            else:
                load_statistics(point.statistics, obs_space.shape)
        except UsageError as exc:
            raise ConfigError(f"--resume: {exc}") from None
    return changes


def _legacy_saved(model_zip: pathlib.Path):
    """The spaces of a trusted pickle-only checkpoint (``--trust-pickles``: this unpickles it)."""
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, _, _ = load_from_zip_file(model_zip, device="cpu", load_data=True)
        return data["observation_space"], data["action_space"], None
    except Exception as exc:  # a truncated or foreign zip fails anywhere inside zipfile / torch / pickle
        raise ConfigError(f"--resume: {model_zip}: not a loadable stable-baselines3 model "
                          f"({type(exc).__name__}: {str(exc)[:120]})") from None


def _record(paths: RunPaths, cfg: RunConfig, notes: list[str], command: str, resume: bool,
            changes: dict[str, tuple[Any, Any]], point: Optional[ResumePoint] = None) -> None:
    """The run's own account of this command: ``config.yaml`` (a fresh run, or a resume that changed
    allowed keys: it then describes the run from here on), ``command.txt`` and ``history.json``."""
    if not resume or changes:
        resolved = cfg.to_dict()
        resolved["ppo_hyperparams"] = None  # ppo: below is complete
        header = (f"# Resolved run config written by `prosthesis train` on {time.strftime('%Y-%m-%d %H:%M:%S')}.\n"
                  + "".join(f"# {n}\n" for n in notes)
                  + (f"# Changed on --resume (history.json): {', '.join(changes)}\n" if changes else "")
                  + "# Reproduce: prosthesis train --config THIS_FILE --out NEW_DIR\n")
        atomic_write_yaml(paths.config, resolved, header=header)
    previous = paths.command.read_text(encoding="utf-8") if paths.command.is_file() else ""
    atomic_write_text(paths.command, previous + command + "\n")
    history = read_json(paths.history)
    entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command, "pid": os.getpid(),
             "host": socket.gethostname(), "resume": resume,
             "from_step": point.step if point is not None else 0,
             "changed": {k: {"from": old, "to": new} for k, (old, new) in changes.items()}}
    atomic_write_json(paths.history, (history if isinstance(history, list) else []) + [entry])
    if changes:
        print("train --resume: changed " + "; ".join(f"{k}: {o!r} -> {n!r}" for k, (o, n) in changes.items())
              + " (recorded in history.json)", flush=True)


def run(args: argparse.Namespace) -> int:
    """``prosthesis train``: every check first (the module docstring says which), under the folder's
    lock when the folder exists, then the run's files (:func:`_record`), then :func:`train`."""
    overrides = parse_assignments(args.overrides)
    if args.total_timesteps is not None:
        overrides["total_timesteps"] = args.total_timesteps
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.out is None and args.resume:
        raise ConfigError("--resume: name the run folder with --out")
    if args.config is None and not args.resume:
        raise ConfigError("--config: required (a run config such as configs/envs/drop.yaml), unless --resume")
    if args.out is not None and pathlib.Path(args.out).exists() and not pathlib.Path(args.out).is_dir():
        raise ConfigError(f"--out: {args.out} is a file, not a run folder")

    trust = bool(getattr(args, "trust_pickles", False))
    stored: Optional[dict[str, Any]] = None
    if args.resume:
        paths = RunPaths(pathlib.Path(args.out))
        if not paths.root.is_dir():
            raise ConfigError(f"--out: {paths.root}: no such run folder to --resume")
        if paths.config.is_file():
            stored = load_yaml(paths.config)
        elif args.config is None:
            raise ConfigError(f"--resume: {paths.root} has no config.yaml; give --config")
    cfg, notes = load_run_config(args.config if args.config else paths.config, overrides)
    if args.out is None:
        args.out = f"runs/{pathlib.Path(args.config).stem}-seed{cfg.seed}"
    paths = RunPaths(pathlib.Path(args.out))
    command = _command_line(args, paths.root)
    lock = RunLock(paths.lock)
    existed = paths.root.is_dir()
    try:
        if existed:  # before reading its model and statistics: a live trainer may be writing them
            lock.acquire(command)
        if not args.resume and paths.has_run():
            raise ConfigError(f"--out: {paths.root} already holds a run; continue it with --resume or choose "
                              "another --out")
        spaces = validate_env(cfg.env_id, cfg.env_kwargs)
        if cfg.constraint.enabled:
            from .constraint import check_constraint_env

            check_constraint_env(cfg)
        point = (find_resume_point(paths, cfg.vecnormalize.enabled, trust_pickles=trust)
                 if args.resume else None)
        if point is not None and point.note:
            print(f"train --resume: {point.note}", file=sys.stderr, flush=True)
        changes = _check_resume(cfg, paths, stored, spaces, point) if args.resume else {}
        if not existed:
            try:
                paths.root.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ConfigError(f"--out: cannot create {paths.root}: {exc.strerror}") from None
            lock.acquire(command)
            if paths.has_run():  # another trainer came and went between the checks and the lock
                raise ConfigError(f"--out: {paths.root} already holds a run; continue it with --resume")
        _record(paths, cfg, notes, command, args.resume, changes, point)
        with lock.sigterm_interrupts():
            return train(cfg, paths, resume=args.resume, point=point)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the last complete checkpoint stands
        again = shlex.join(["prosthesis", "train", "--out", str(paths.root), "--resume"])
        print(f"\ntrain: interrupted; continue with: {again}", file=sys.stderr, flush=True)
        return 130
    except OSError as exc:  # a full disk, a folder gone read-only: every file is atomic, the run stands
        if not (paths.root.is_dir() and lock.held):
            raise
        again = shlex.join(["prosthesis", "train", "--out", str(paths.root), "--resume"])
        manifest = paths.read_latest_checkpoint()
        kept = f"its last complete checkpoint is step {manifest['step']}" if manifest else "it has no checkpoint yet"
        print(f"prosthesis train: error: cannot write {exc.filename or paths.root}: {exc.strerror or exc}; the "
              f"run folder is consistent ({kept}); make room, then continue with: {again}", file=sys.stderr,
              flush=True)
        return 1
    finally:
        lock.release()


# ---- training ------------------------------------------------------------------------------------


def _die_with_parent(parent_pid: int) -> bool:
    """In a forked SubprocVecEnv worker on Linux: ask the kernel to SIGKILL this process when the
    trainer dies (a forked worker would otherwise outlive a ``kill -9``-ed trainer: each worker holds
    copies of the other workers' pipe ends, so none of them sees EOF).  Returns whether it is armed."""
    if not sys.platform.startswith("linux") or os.getpid() == parent_pid:
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if os.getppid() != parent_pid:
        os._exit(1)  # the trainer died before the request took effect
    return True


def _make_monitored_env(env_id: str, env_kwargs: dict, fork_parent: Optional[int] = None, worker: bool = False):
    from stable_baselines3.common.monitor import Monitor

    import prosthesis_env  # noqa: F401  (registers the env ids in a fresh worker process)

    if worker:
        # A SubprocVecEnv worker leaves stopping to the trainer: Ctrl-C (sent to the whole process
        # group) or a scheduler's SIGTERM to every process would kill it mid-step, and the trainer
        # waiting on its pipe with it.  The trainer closes it (prosthesis_agents.vec.close_vec_env); a
        # trainer that dies is seen as the pipe's end (and, forked on Linux, by PR_SET_PDEATHSIG).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if fork_parent is not None:
        _die_with_parent(fork_parent)
    return Monitor(make_env(env_id, env_kwargs))


def _start_method(cfg: RunConfig) -> str:
    method = cfg.start_method
    if method == "auto":  # fork is fast; only safe to use before any thread exists
        fork_ok = (sys.platform.startswith("linux") and threading.active_count() == 1
                   and "fork" in multiprocessing.get_all_start_methods())
        method = "fork" if fork_ok else "forkserver"
    return method


def build_vec_env(cfg: RunConfig, seed: int):
    """``n_envs`` monitored envs, seeded ``seed + i``: the env's batched vector env, SubprocVecEnv
    or DummyVecEnv as ``cfg.vec_env`` says (agents/vec.py)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from .vec import has_batched_env, make_batched_vec_env

    kind = cfg.vec_env
    if kind == "auto":
        # the batched env steps the in-house walkers only (ProsthesisWalkVectorEnv refuses others)
        lcp = cfg.env_kwargs.get("backend", "lcp") == "lcp"
        kind = "batched" if lcp and has_batched_env(cfg.env_id) else "subproc"
    if kind == "batched":
        venv = make_batched_vec_env(cfg.env_id, cfg.env_kwargs, cfg.n_envs)
    elif cfg.n_envs == 1 or kind == "dummy":
        venv = DummyVecEnv([functools.partial(_make_monitored_env, cfg.env_id, dict(cfg.env_kwargs))
                            for _ in range(cfg.n_envs)])
    else:
        method = _start_method(cfg)
        parent = os.getpid() if method == "fork" else None
        fns = [functools.partial(_make_monitored_env, cfg.env_id, dict(cfg.env_kwargs), parent, True)
               for _ in range(cfg.n_envs)]
        venv = SubprocVecEnv(fns, start_method=method)
    venv.seed(seed)
    return venv


def ppo_kwargs(cfg: RunConfig) -> dict[str, Any]:
    """The PPO constructor's keyword arguments for ``cfg.ppo``."""
    import torch
    from stable_baselines3.common.utils import LinearSchedule

    p = cfg.ppo
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU,
                  "leaky_relu": torch.nn.LeakyReLU}[p.activation_fn]
    lr: Any = p.learning_rate
    if p.lr_schedule == "linear":
        lr = LinearSchedule(p.learning_rate, 0.0, 1.0)
    return dict(
        learning_rate=lr,
        n_steps=p.n_steps,
        batch_size=p.batch_size,
        n_epochs=p.n_epochs,
        gamma=p.gamma,
        gae_lambda=p.gae_lambda,
        clip_range=p.clip_range,
        ent_coef=p.ent_coef,
        vf_coef=p.vf_coef,
        max_grad_norm=p.max_grad_norm,
        target_kl=p.target_kl,
        normalize_advantage=p.normalize_advantage,
        use_sde=p.use_sde,
        sde_sample_freq=p.sde_sample_freq,
        policy_kwargs=dict(net_arch=list(p.net_arch), activation_fn=activation, log_std_init=p.log_std_init,
                           ortho_init=p.ortho_init),
    )


def _progress_bar_available() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


def _baseline_returns(cfg: RunConfig, paths: RunPaths, make_eval_env, episodes: int, seed: int) -> dict[str, float]:
    """Mean return of the paper's constant controller on the evaluation episodes (the reference line
    of ``training_curve.png``), cached in ``baselines.json`` for the same env and episodes."""
    from .baselines import available_baselines, make_baseline
    from .episodes import run_episodes, summarize

    # "sized": the device sized for each episode's patient (a cache from before that is recomputed)
    key = {"env_id": cfg.env_id, "env_kwargs": cfg.to_dict()["env_kwargs"], "episodes": episodes, "seed": seed,
           "sized": "per_patient"}
    cache = paths.root / "baselines.json"
    cached = read_json(cache)
    if isinstance(cached, dict) and cached.get("key") == key:
        return dict(cached.get("mean_return", {}))
    env = make_eval_env()
    out = {}
    try:
        if "constant" in available_baselines(env):
            try:
                results = run_episodes(env, make_baseline("constant", env), episodes, seed)
                out["constant"] = summarize(results)["return"]["mean"]
            except ConfigError:
                pass
    finally:
        env.close()
    atomic_write_json(cache, {"key": key, "mean_return": out})
    return out


def _remove_stale_temporaries(paths: RunPaths) -> None:
    """Temporary files (``.NAME.XXXX.tmp``) a killed run left behind: never read, safe to drop."""
    for folder in (paths.root, paths.checkpoints):
        for tmp in folder.glob(".*.tmp"):
            try:
                tmp.unlink()
            except OSError:
                pass


def train(cfg: RunConfig, paths: RunPaths, resume: bool = False, point: Optional[ResumePoint] = None) -> int:
    """Train (or continue from ``point``, :func:`~prosthesis_agents.checkpoints.find_resume_point`)
    the run in ``paths`` to ``cfg.total_timesteps``; returns 0."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    from .callbacks import EVAL_SEED_OFFSET, RunCallback, _save_model_and_stats

    if cfg.torch_threads > 0:
        torch.set_num_threads(cfg.torch_threads)
    if resume:
        _remove_stale_temporaries(paths)
    if resume and point is None:
        print(f"train --resume: {paths.root} has no checkpoint and no trained model yet; starting from step 0",
              flush=True)
    start = point.step if point is not None else 0
    history: list[dict[str, Any]] = []
    best_mean: Optional[float] = None
    if resume:
        rows = read_json(paths.evaluations_json)  # a damaged file is an empty history, not a traceback
        history = [r for r in (rows if isinstance(rows, list) else []) if isinstance(r, dict)
                   and isinstance(r.get("timesteps"), int) and r["timesteps"] <= start]
        best = read_json(paths.best_info)
        value = best.get("mean_return") if isinstance(best, dict) else None
        if isinstance(value, (int, float)) and not isinstance(value, bool) and paths.best_model.is_file():
            best_mean = float(value)

    set_random_seed(seed_at(cfg.seed, start))
    from .vec import TimedVecEnv

    venv = TimedVecEnv(build_vec_env(cfg, seed_at(cfg.seed, start)))  # the envs' share of the rollouts
    vn_cfg = cfg.vecnormalize
    if vn_cfg.enabled:
        if point is not None and point.legacy and point.vecnormalize_pkl is not None:  # --trust-pickles
            venv = VecNormalize.load(str(point.vecnormalize_pkl), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, norm_obs=vn_cfg.norm_obs, norm_reward=vn_cfg.norm_reward,
                                clip_obs=vn_cfg.clip_obs, clip_reward=vn_cfg.clip_reward,
                                gamma=cfg.ppo.gamma, epsilon=vn_cfg.epsilon)
            if point is not None and point.statistics is not None:
                apply_statistics(venv, load_statistics(point.statistics, venv.observation_space.shape))
    if point is not None and point.legacy:  # --trust-pickles: SB3's own loader
        from .policies import load_model

        kw = ppo_kwargs(cfg)  # the optimiser's schedule of the config (a resume may change it)
        model = load_model(point.model_zip, env=venv, device=cfg.device,
                           **{k: kw[k] for k in RESUMABLE_PPO if k in kw})
    else:
        # the model of the config (its network, its optimiser's schedule: a resume may change that),
        # then a checkpoint's weights, optimiser state and step counter, read as data
        model = PPO(cfg.ppo.policy, venv, seed=seed_at(cfg.seed, start), device=cfg.device, verbose=0,
                    **ppo_kwargs(cfg))
        if point is not None:
            data = load_weights(point.weights)
            model.policy.load_state_dict(data["policy"])
            model.policy.optimizer.load_state_dict(data["optimizer"])
            model.num_timesteps = point.step
            model._n_updates = int(data.get("n_updates", 0))
    if point is not None:
        print(f"train: resuming {paths.root} from step {model.num_timesteps} (checkpoint {point.name})", flush=True)
    formats = []
    if importlib.util.find_spec("tensorboard") is not None:
        from stable_baselines3.common.logger import TensorBoardOutputFormat

        formats.append(TensorBoardOutputFormat(str(paths.tensorboard)))
    model.set_logger(Logger(folder=str(paths.root), output_formats=formats))

    def make_eval_env():
        return make_env(cfg.env_id, cfg.env_kwargs)

    eval_seed = seed_at(cfg.seed, EVAL_SEED_OFFSET)
    baselines = _baseline_returns(cfg, paths, make_eval_env, cfg.eval_episodes, eval_seed)
    bar = _progress_bar_available()
    cb = RunCallback(cfg, paths, make_eval_env, history, best_mean, last_checkpoint_step=start,
                     total_timesteps=cfg.total_timesteps, progress_line=not bar, baselines=baselines)
    callbacks = [cb]
    if cfg.constraint.enabled:  # the asymmetry weights as Lagrange multipliers (agents/constraint.py)
        from .constraint import SymmetryConstraint, initial_multipliers

        mult = initial_multipliers(cfg, paths, make_eval_env, eval_seed, int(model.num_timesteps))
        print(f"train: symmetry constraint: mean |step-length SI| <= {mult.bound_length:.4f}, "
              f"|step-time SI| <= {mult.bound_time:.4f}; multipliers from {mult.length:.3g}, {mult.time:.3g}",
              flush=True)
        callbacks.append(SymmetryConstraint(cfg, paths, mult))
    remaining = cfg.total_timesteps - int(model.num_timesteps)
    print(f"train: {cfg.env_id}, {cfg.n_envs} env(s), PPO to {cfg.total_timesteps} steps "
          f"(rollout {cfg.rollout_size}), run folder {paths.root}"
          + "".join(f"; {k} (classical) {v:.3f} on the eval episodes" for k, v in baselines.items()), flush=True)
    t0 = time.time()
    learn_seconds = 0.0
    # a safe point for a stop signal in every forward pass (updates, evaluations: runlock.check_stop)
    stop_hook = torch.nn.modules.module.register_module_forward_pre_hook(lambda module, args: check_stop())
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=point is None,
                        progress_bar=bar, tb_log_name="ppo")
            learn_seconds = time.time() - t0
        if getattr(cb, "model", None) is None:  # nothing learnt (SB3 sets .model in init_callback): evaluate, save
            cb.init_callback(model)
        step = int(model.num_timesteps)
        if cb.last_eval_step != step:
            row = cb.evaluate()
            print(f"[eval] step {step}: mean return {row['mean_return']:.3f} ± {row['std_return']:.3f}"
                  + ("  (new best)" if row.get("new_best") else ""), flush=True)
        if cb.last_checkpoint_step != step or paths.read_latest_checkpoint() is None:
            cb.checkpoint()
        _save_model_and_stats(model, paths.model, paths.vecnormalize)
    finally:
        stop_hook.remove()
        cb.close()
        venv.close()
    last = cb.history[-1] if cb.history else None
    print(f"train: done, {int(model.num_timesteps)} steps in {time.time() - t0:.0f} s; "
          + (f"final eval {last['mean_return']:.3f} ± {last['std_return']:.3f}, " if last else "")
          + (f"best {cb.best_mean:.3f}; " if cb.best_mean is not None else "")
          + f"model {paths.model}", flush=True)
    if learn_seconds > 0:
        sp = cb.time_split(learn_seconds)
        env = (f" (envs {sp['rollout_env_s']:.0f} s, policy forward + buffer {sp['rollout_policy_s']:.0f} s)"
               if "rollout_env_s" in sp else "")
        print(f"train: time split of {sp['total_s']:.0f} s: rollouts {sp['rollout_s']:.0f} s{env}, "
              f"PPO updates {sp['update_s']:.0f} s, evaluations + checkpoints {sp['eval_checkpoint_s']:.0f} s",
              flush=True)
    print(f"evaluate it: {shlex.join(['prosthesis', 'evaluate', str(paths.root), '--controller', 'constant'])}",
          flush=True)
    return 0

