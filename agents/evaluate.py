"""``prosthesis evaluate``: saved policies and the classical controllers, side by side, like for like.

Examples::

    prosthesis evaluate runs/quickstart                          # the run's final model, 20 episodes
    prosthesis evaluate runs/quickstart --controller constant    # beside the paper's passive device
    prosthesis evaluate --controller constant --controller fsm   # classical controllers only
    prosthesis evaluate runs/a runs/b --controller constant --json --plot cmp.png

Every policy — a trained model (its VecNormalize statistics applied to the observation) or a
classical controller from :mod:`prosthesis_agents.baselines` — is an object with
``predict(obs, deterministic=True) -> (action, None)`` and runs through the same episode loop
(:func:`run_episodes`) on the same env with the same episode seeds (episode ``i`` resets with
``seed + i``), so the numbers compare like for like.  A run trained with VecNormalize is refused
when its statistics are missing or do not match (:func:`load_policy`); ``--no-normalize`` evaluates
it on raw observations on purpose.  Actions are deterministic unless
``--stochastic``.

Per episode it records the return, the length, failures, physics errors, every ``info["reward_*"]``
term and the env's episode-end metrics (:mod:`prosthesis_agents.episodes`); the table gives mean ±
sd (sample standard deviation) over the episodes.

The command is here; the rooms it uses: :mod:`prosthesis_agents.episodes` (the episode loop and the
aggregation), :mod:`prosthesis_agents.policies` (the trained policies, loaded),
:mod:`prosthesis_agents.media` (the plot and the video).  Their public names are importable from
here too (``from prosthesis_agents.evaluate import run_episodes``).
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from typing import Any

from prosthesis_env import strict_json
from prosthesis_env.config import ConfigError

from . import config as cfgmod
from .baselines import BASELINE_NAMES, make_baseline
from .episodes import (
    EPISODE_END_KEYS,
    EpisodeResult,
    format_number,
    format_table,
    run_episode,
    run_episodes,
    summarize,
)
from .media import check_writable, plot_evaluation, record_video
from .policies import (
    LoadedPolicy,
    ObsNormalizer,
    SB3Policy,
    load_model,
    load_policy,
    load_vecnormalize,
)
from .safe_format import TRUST_FLAG

__all__ = [
    "EPISODE_END_KEYS",
    "EpisodeResult",
    "ObsNormalizer",
    "SB3Policy",
    "LoadedPolicy",
    "load_policy",
    "load_model",
    "load_vecnormalize",
    "run_episode",
    "run_episodes",
    "summarize",
    "format_table",
    "format_number",
    "plot_evaluation",
    "record_video",
    "add_cli",
    "run",
]


# ---- the command ---------------------------------------------------------------------------------


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate saved policies and/or the classical controllers side by side",
        description=textwrap.fill(
            "Run saved PPO policies (a run folder or a model .zip) and/or the classical prosthesis "
            "controllers (--controller) through one episode loop on the same env and episode seeds; "
            "print mean ± sd over the episodes of the return, episode length, failures, physics "
            "errors, every reward_* term and the env's episode-end metrics (gait metrics on the "
            "walking env, peak stump deceleration on the drop env)."
        ),
        epilog="example: prosthesis evaluate runs/quickstart --controller constant --plot eval.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("runs", nargs="*", metavar="RUN_DIR_OR_MODEL",
                   help="run folders (prosthesis train --out) or model .zip files")
    p.add_argument("--controller", action="append", default=[], metavar="NAME",
                   help=f"a baseline to evaluate too (repeatable): {', '.join(BASELINE_NAMES)} (random: uniform "
                        "actions, seeded)")
    p.add_argument("--controller-config", default=None, metavar="FILE.yaml",
                   help="controller parameters (e.g. prosthesis_env/configs/controllers/default.yaml); "
                        "default: built-in")
    p.add_argument("--env", default=None, metavar="ENV_ID",
                   help="environment id (default: the run's env, else ProsthesisDrop-v0)")
    p.add_argument("--set", dest="env_overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override an env kwarg (repeatable), over the run's env_kwargs")
    p.add_argument("--episodes", type=int, default=20, help="episodes per policy (default 20)")
    p.add_argument("--seed", type=int, default=0, help="episode i resets with seed + i (default 0)")
    p.add_argument("--stochastic", action="store_true", help="sample the trained policies' actions")
    p.add_argument("--load", choices=("final", "best", "checkpoint"), default="final",
                   help="which model of a run folder: final model.zip (default), best_model.zip, "
                        "or the last checkpoint")
    p.add_argument("--no-normalize", dest="normalize", action="store_false",
                   help="evaluate the trained policies on raw observations, without their VecNormalize "
                        "statistics (on purpose: a run trained with VecNormalize refuses to evaluate "
                        "without them otherwise)")
    p.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="per-episode returns and episode 0's action and stump signal vs time")
    p.add_argument("--video", default=None, metavar="FILE.mp4",
                   help="render episode 0 of the first policy (envs with render_mode='rgb_array')")
    p.add_argument(TRUST_FLAG, dest="trust_pickles", action="store_true",
                   help="load an older run folder that holds only SB3's pickles (model.zip, vecnormalize.pkl); "
                        "loading a pickle can run any code it carries, so only for a folder you trust "
                        "(docs/run_folders.md)")
    p.set_defaults(func=run)


def _normalization_note(lp: LoadedPolicy, normalize: bool) -> str:
    """The table footer's account of the observations the policy saw."""
    if lp.policy.normalizer is not None:
        return f" + {lp.vecnormalize_path.name}"
    if not normalize:
        return " on raw observations (--no-normalize: its VecNormalize statistics not applied)"
    if lp.vecnormalize_path is not None:  # statistics of a VecNormalize with norm_obs off
        return f" + {lp.vecnormalize_path.name} (observations not normalised: norm_obs false)"
    return " (trained without VecNormalize)"


def _unique(label: str, taken: set[str]) -> str:
    out, i = label, 2
    while out in taken:
        out, i = f"{label}#{i}", i + 1
    taken.add(out)
    return out


def run(args: argparse.Namespace) -> int:
    if not args.runs and not args.controller:
        raise ConfigError("evaluate: give a run folder / model .zip and/or --controller NAME")
    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if not 0 <= args.seed < cfgmod.SEED_LIMIT - args.episodes:
        raise ConfigError(f"--seed: must be in [0, 2**32 - --episodes) (episode i resets with seed + i, numpy's "
                          f"seeds), got {args.seed}")
    import prosthesis_env  # noqa: F401  (registers the env ids)

    for option, path in (("--plot", args.plot), ("--video", args.video)):
        if path:  # before the evaluation runs: a figure that cannot be written is known now
            check_writable(option, path)
    trust = bool(getattr(args, "trust_pickles", False))
    loaded = [load_policy(t, args.load, normalize=args.normalize, trust_pickles=trust) for t in args.runs]
    # the environment: --env, else the runs' (they must agree), else the drop env
    env_id, env_kwargs = args.env, {}
    run_envs = {(lp.config or {}).get("env_id") for lp in loaded} - {None}
    if env_id is None:
        if len(run_envs) > 1:
            raise ConfigError(f"--env: the runs were trained on different envs {sorted(run_envs)}; pick one")
        env_id = run_envs.pop() if run_envs else "ProsthesisDrop-v0"
    kw_sets = [json.dumps((lp.config or {}).get("env_kwargs") or {}, sort_keys=True) for lp in loaded
               if (lp.config or {}).get("env_id") == env_id]
    if len(set(kw_sets)) > 1:
        print("evaluate: the runs used different env_kwargs; evaluating all on the first run's",
              file=sys.stderr)
    if kw_sets:
        env_kwargs = json.loads(kw_sets[0])
    overrides = cfgmod.yaml_numbers(cfgmod.parse_assignments(args.env_overrides))
    if overrides:
        env_kwargs = cfgmod.deep_merge(env_kwargs, cfgmod.nest_dotted(overrides))
    cfgmod.validate_env(env_id, env_kwargs)
    env = cfgmod.make_env(env_id, env_kwargs)

    policies: list[tuple[str, Any]] = []
    taken: set[str] = set()
    for lp in loaded:
        m = lp.policy.model
        if m.observation_space.shape != env.observation_space.shape or m.action_space.shape != env.action_space.shape:
            raise ConfigError(
                f"evaluate: {lp.model_path} expects observations {m.observation_space.shape} and actions "
                f"{m.action_space.shape}; {env_id} has {env.observation_space.shape} and "
                f"{env.action_space.shape}"
            )
        policies.append((_unique(lp.label, taken), lp.policy))
    for name in args.controller:
        policies.append((_unique(name, taken), make_baseline(name, env, args.controller_config)))

    deterministic = not args.stochastic
    results: dict[str, list[EpisodeResult]] = {}
    for label, policy in policies:
        if isinstance(policy, SB3Policy):
            from stable_baselines3.common.utils import set_random_seed

            set_random_seed(args.seed)  # --stochastic: the same sampled actions on every call
        results[label] = run_episodes(env, policy, args.episodes, args.seed, deterministic,
                                      record_first=bool(args.plot))
    env.close()
    summaries = {label: summarize(r) for label, r in results.items()}

    if args.json:
        out = {
            "env_id": env_id,
            "env_kwargs": cfgmod.plain_data(env_kwargs),
            "episodes": args.episodes,
            "seed": args.seed,
            "deterministic": deterministic,
            "policies": summaries,
            "sources": {lp.label: {"model": str(lp.model_path),
                                   "vecnormalize": str(lp.vecnormalize_path) if lp.vecnormalize_path else None,
                                   "normalized": lp.policy.normalizer is not None}
                        for lp in loaded},
        }
        print(strict_json.dumps(out, indent=2, default=cfgmod.json_default))
    else:
        title = (f"{env_id}: {args.episodes} episodes per policy, seeds {args.seed}..{args.seed + args.episodes - 1}, "
                 f"{'deterministic' if deterministic else 'stochastic'} actions; mean ± sd")
        print(format_table(summaries, title))
        for lp in loaded:
            print(f"  {lp.label}: {lp.model_path}" + _normalization_note(lp, args.normalize))
    sys.stdout.flush()
    out = sys.stderr if args.json else sys.stdout
    if args.plot:
        try:
            plot_evaluation(results, args.plot, title=f"{env_id}")
        except OSError as exc:  # a disk that filled up or went read-only during the evaluation
            print(f"prosthesis evaluate: cannot write the plot {args.plot}: {exc.strerror or exc}; the results "
                  "above stand", file=sys.stderr, flush=True)
            return 1
        print(f"plot: {args.plot}", file=out, flush=True)
    if args.video:
        label, policy = policies[0]
        why = record_video(env_id, env_kwargs, policy, args.seed, args.video, deterministic)
        print(f"video: {args.video} ({label}, episode 0)" if why is None else f"video: skipped: {why}",
              file=out if why is None else sys.stderr)
    return 0
