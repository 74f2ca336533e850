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
import json
import pathlib
import shlex
import signal
import sys
import textwrap
import time
from collections.abc import Mapping, Sequence
from typing import Any, Optional

from prosthesis_env.config import ConfigError, parse_assignments

from . import config as cfgmod
from . import sweep_trials
from .sweep_plan import (
    DEFAULT_EVAL_SETS,
    DID_NOT_FINISH,
    EVALUATION_FILE,
    TRAIN_SET,
    TrialSpec,
    _configuration_envs,
    configurations,
    eval_env_kwargs,
    load_eval_sets,
    parse_grid,
    plan_trials,
    trial_state,
    validate_eval_sets,
)
from .sweep_report import (
    REDUCTION_METRICS,
    SWEEP_METRICS,
    describe_eval_set,
    format_sweep_table,
    plot_training_curves,
    rebaseline,
    summarize_sweep,
    trial_values,
)
from .sweep_trials import evaluate_trial, run_trial, trial_outcome

__all__ = [
    "SWEEP_METRICS",
    "REDUCTION_METRICS",
    "TRAIN_SET",
    "EVALUATION_FILE",
    "DID_NOT_FINISH",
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
    "rebaseline",
    "describe_eval_set",
    "format_sweep_table",
    "plot_training_curves",
    "add_cli",
    "run",
]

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
                summary = sweep_trials._evaluate_policy(env["env_id"], env["env_kwargs"], None, episodes, seed,
                                                        controller=name)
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
            ray_errors = sweep_trials._run_on_ray(pending, config, args.episodes, args.eval_seed, out, args.address,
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
        outcome, evaluation = sweep_trials.trial_outcome(s, ray_errors, args.episodes, args.eval_seed, eval_sets)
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
