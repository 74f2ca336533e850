"""``prosthesis quickstart``: the README's first command — train PPO on the walking patient, then
show it beside the classical devices.

It trains the run config (``configs/envs/quickstart.yaml``: ``ProsthesisWalk-v1`` on the batched
vector env, a few minutes here) into ``--out`` with ``prosthesis train --resume`` semantics (a
finished run is reused, an interrupted one continues), then evaluates the run's final policy, the
paper's constant impedance and the finite-state impedance controller on the same ``--episodes``
episode seeds (``seed + i``, as ``prosthesis evaluate``) and writes into the run folder:

* ``quickstart.txt``: the table (falls, peak stump deceleration at the prosthetic heel strike and
  over the whole stride, both symmetry indices, speed, return), also printed;
* ``summary.json``: the table's numbers per controller and the headline keys
  ``policy_peak_stump_decel_g``, ``constant_peak_stump_decel_g``, ``fsm_peak_stump_decel_g``,
  ``policy_falls``, ``episodes``, ``reduction_vs_constant`` (fraction), the model's SHA-256;
* ``quickstart.png``: the peak stump deceleration of every prosthetic stride of every episode,
  per controller, and one stride's stump signal (episode 0) with the loading window shaded.

A second call whose ``summary.json`` belongs to the same model file, episodes and seed only
re-prints it.  The measures are defined in prosthesis_env.gait.metrics.
"""

from __future__ import annotations

import argparse
import hashlib
import pathlib
import shlex
import shutil
import sys
import time
from typing import Any

import numpy as np

from prosthesis_env.atomic import atomic_path
from prosthesis_env.config import ConfigError
from prosthesis_env.gait.metrics import STUMP_WINDOW_S, stump_peaks

from . import config as cfgmod
from .baselines import make_baseline
from .episodes import format_number, run_episode, summarize
from .policies import load_policy

__all__ = ["add_cli", "run", "evaluate_quickstart", "format_quickstart", "ROWS"]

DEFAULT_CONFIG = "configs/envs/quickstart.yaml"
#: The columns, in order: the trained policy and the two classical devices.
CONTROLLERS = ("policy", "constant", "fsm")
_LABELS = {"policy": "PPO policy", "constant": "constant (paper)", "fsm": "finite-state"}
#: (row label, key of gait_metrics or a special key); all means over the episodes
ROWS = (
    ("falls", "falls"),
    ("peak stump decel. at prosthetic HS, 0-200 ms (g)", "peak_stump_decel_g_mean"),
    ("peak stump decel. over the stride (g)", "peak_stump_decel_stride_g_mean"),
    ("step-length SI", "step_length_si"),
    ("step-time SI", "step_time_si"),
    ("speed (m/s)", "speed_m_s"),
    ("return", "return"),
)
SIGNALS = ("time", "acc_axial")


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "quickstart",
        help="train PPO on the walking patient (minutes) and compare it with the classical devices",
        description="\n\n".join(__doc__.split("\n\n")[1:]).replace("``", ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--config", default=DEFAULT_CONFIG, metavar="FILE.yaml",
                   help=f"run config (default {DEFAULT_CONFIG})")
    p.add_argument("--out", default="runs/quickstart", metavar="RUN_DIR", help="run folder (default runs/quickstart)")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes per controller (default 20)")
    p.add_argument("--seed", type=int, default=0, help="episode i resets with seed + i (default 0)")
    p.set_defaults(func=run)


def _sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stride_rows(env) -> np.ndarray:
    """The finished episode's per-stride stump peaks (:func:`~prosthesis_env.gait.metrics.stump_peaks`)."""
    u = env.unwrapped
    w = u.walker
    return stump_peaks(w.signals(SIGNALS), w.events(), t_start=u.metrics_warmup_s)


def evaluate_quickstart(run_dir: pathlib.Path, episodes: int, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """(summary, figure data): the run's final policy and the classical devices on the same
    episode seeds, with every prosthetic stride's stump peaks and episode 0's stump signal."""
    lp = load_policy(run_dir)
    cfg = lp.config or {}
    env_id, env_kwargs = cfg.get("env_id"), cfg.get("env_kwargs") or {}
    env = cfgmod.make_env(env_id, env_kwargs)
    if not hasattr(env.unwrapped, "walker"):
        raise ConfigError(f"quickstart: {env_id} is not a walking env (the comparison needs its walker's signals)")
    policies = {"policy": lp.policy}
    for name in CONTROLLERS[1:]:
        policies[name] = make_baseline(name, env)
    results, figure = {}, {}
    for name, policy in policies.items():
        eps, strides = [], []
        for i in range(episodes):
            eps.append(run_episode(env, policy, seed + i))
            strides.append(_stride_rows(env))
            if i == 0:
                sig = env.unwrapped.walker.signals(SIGNALS)
        results[name] = eps
        figure[name] = {"strides": strides, "signal": sig}
    env.close()
    summary: dict[str, Any] = {
        "env_id": env_id, "env_kwargs": cfgmod.plain_data(env_kwargs), "episodes": episodes, "seed": seed,
        "model": str(lp.model_path), "model_sha256": _sha256(lp.model_path), "controllers": {},
    }
    for name, eps in results.items():
        s = summarize(eps)
        row = {"falls": s["failures"]["count"], "return": s["return"]["mean"], "return_sd": s["return"]["sd"],
               "per_episode_peak_stump_decel_g": [r.metrics.get("peak_stump_decel_g_mean") for r in eps],
               "per_episode_return": [r.episode_return for r in eps]}
        for _, key in ROWS:
            if key in s["metrics"]:
                row[key] = s["metrics"][key]["mean"]
                row[key + "_sd"] = s["metrics"][key]["sd"]
        summary["controllers"][name] = row
    c = summary["controllers"]
    for name in CONTROLLERS:
        summary[f"{name}_peak_stump_decel_g"] = c[name].get("peak_stump_decel_g_mean")
        summary[f"{name}_falls"] = c[name]["falls"]
    p, k = summary["policy_peak_stump_decel_g"], summary["constant_peak_stump_decel_g"]
    summary["reduction_vs_constant"] = None if p is None or not k else 1.0 - p / k
    return summary, figure


def _cell(row: dict[str, Any], key: str) -> str:
    v = row.get(key)
    if v is None:
        return "-"
    if key == "falls":
        return str(v)
    sd = row.get(key + "_sd")
    return format_number(v) + ("" if sd is None else " ± " + format_number(sd, like=v))


def format_quickstart(summary: dict[str, Any]) -> str:
    """The quick start's table (rows: :data:`ROWS`; columns: the policy and the classical devices)."""
    c = summary["controllers"]
    names = [n for n in CONTROLLERS if n in c]
    cells = [[label] + [_cell(c[n], key) for n in names] for label, key in ROWS]
    head = [""] + [_LABELS[n] for n in names]
    widths = [max(len(r[i]) for r in cells + [head]) for i in range(len(head))]
    line = lambda r: "  ".join([r[0].ljust(widths[0])] + [x.rjust(w) for x, w in zip(r[1:], widths[1:])])  # noqa: E731
    n, s = summary["episodes"], summary["seed"]
    out = [f"{summary['env_id']}: {n} episodes per controller, seeds {s}..{s + n - 1}, mean ± sd over the episodes",
           line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in cells]
    red = summary.get("reduction_vs_constant")
    if red is not None:
        out.append(f"PPO policy vs the constant device: peak stump deceleration at the prosthetic heel strike "
                   f"{-100 * red:+.0f} %, {summary['policy_falls']} falls in {n} episodes")
    return "\n".join(out)


def plot_quickstart(figure: dict[str, Any], path: pathlib.Path, title: str) -> None:
    """Left: every prosthetic stride's peak stump deceleration in the loading window, per
    controller (all episodes); right: one stride's stump signal of episode 0 per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 5.0), constrained_layout=True)
    colors = {"policy": "C0", "constant": "C3", "fsm": "C2"}
    for name, d in figure.items():
        rows = np.concatenate([r for r in d["strides"] if len(r)] or [np.zeros((0, 4))])
        x = np.arange(len(rows))
        a0.plot(x, rows[:, 1], ".", ms=3, color=colors[name], label=f"{_LABELS[name]}: 0-200 ms window")
        a0.plot(x, rows[:, 2], "x", ms=3, color=colors[name], alpha=0.35, label=f"{_LABELS[name]}: whole stride")
        ep0 = d["strides"][0]
        if len(ep0) > 2:  # a mid-episode stride: its heel strike and the next
            t0, t1 = ep0[len(ep0) // 2, 0], ep0[len(ep0) // 2 + 1, 0]
            t, acc = d["signal"]["time"], d["signal"]["acc_axial"] / 9.81
            m = (t >= t0 - 0.05) & (t < t1)
            a1.plot(t[m] - t0, acc[m], color=colors[name], label=_LABELS[name])
    a0.set_xlabel("prosthetic stride (all episodes, in order)")
    a0.set_ylabel("peak axial stump deceleration (g)")
    a0.legend(fontsize="x-small", ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    a0.set_title("per stride")
    a1.axvspan(0.0, STUMP_WINDOW_S, color="0.9", label="loading window")
    a1.axvline(0.0, color="0.5", lw=0.8)
    a1.set_xlabel("time after the prosthetic heel strike (s)")
    a1.set_ylabel("axial stump deceleration (g, 30 Hz)")
    a1.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4)
    a1.set_title("one stride (episode 0)")
    fig.suptitle(title, fontsize="small")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def _next_steps(out: pathlib.Path) -> str:
    # the command as it can be typed here: bare where ``prosthesis`` is on PATH as this program, else its path
    exe = sys.argv[0] if pathlib.Path(sys.argv[0]).name == "prosthesis" else "prosthesis"
    on_path = shutil.which("prosthesis")
    if exe != "prosthesis" and on_path and pathlib.Path(on_path).resolve() == pathlib.Path(exe).resolve():
        exe = "prosthesis"
    evaluate = shlex.join([exe, "evaluate", str(out), "--controller", "constant", "--controller", "fsm",
                           "--video", str(out / "walk.mp4")])
    return "\n".join([
        "next:",
        f"  {evaluate}",
        f"  {shlex.quote(exe)} train --config configs/envs/walk_result_fast.yaml  # the longer result config",
        f"  {shlex.quote(exe)} sweep --config configs/envs/walk_headline.yaml --seeds 5 --out runs/headline"
        "  # seeds, CIs",
    ])


def _stored(paths: cfgmod.RunPaths, config: str, episodes: int, seed: int) -> dict[str, Any] | None:
    """The folder's summary.json if it belongs to its current final model, the run config's
    text, the episodes and the seed."""
    f = paths.root / "summary.json"
    if not f.is_file() or not paths.model.is_file():
        return None
    s = cfgmod.read_json(f)
    if not isinstance(s, dict):
        return None
    cfg = pathlib.Path(config)
    weights = paths.model.with_suffix(".pt")  # the policy as loaded (prosthesis_agents.safe_format)
    same = (weights.is_file() and s.get("model_sha256") == _sha256(weights) and cfg.is_file()
            and s.get("config_sha256") == _sha256(cfg) and s.get("episodes") == episodes
            and s.get("seed") == seed and (paths.root / "quickstart.png").is_file())
    return s if same else None


def run(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if args.seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {args.seed}")
    out = pathlib.Path(args.out)
    paths = cfgmod.RunPaths(out)
    summary = _stored(paths, args.config, args.episodes, args.seed)
    if summary is None:
        from . import train

        t0 = time.time()
        ns = argparse.Namespace(config=args.config, overrides=[], out=str(out), resume=out.is_dir(),
                                total_timesteps=None, seed=None)
        rc = train.run(ns)  # refuses a folder of another run config (train --resume)
        if rc != 0:
            return rc
        train_s = time.time() - t0
        print(f"quickstart: evaluating the policy, the constant and the finite-state device on "
              f"{args.episodes} episodes each ...", flush=True)
        summary, figure = evaluate_quickstart(out, args.episodes, args.seed)
        summary["train_call_s"] = round(train_s, 1)
        summary["config"], summary["config_sha256"] = args.config, _sha256(pathlib.Path(args.config))
        plot_quickstart(figure, out / "quickstart.png",
                        f"{summary['env_id']}: {args.episodes} episodes per controller, seeds "
                        f"{args.seed}..{args.seed + args.episodes - 1}")
        cfgmod.atomic_write_text(out / "quickstart.txt", format_quickstart(summary) + "\n")
        cfgmod.atomic_write_json(out / "summary.json", summary)  # last: it marks the evaluation done
    else:
        print(f"quickstart: {out} is finished and evaluated (summary.json matches model.zip); its results:")
    print(format_quickstart(summary))
    print(f"figure: {out / 'quickstart.png'}\nsummary: {out / 'summary.json'}")
    print(_next_steps(out))
    sys.stdout.flush()
    return 0
