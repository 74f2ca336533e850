"""The sweep's report: each trial's values, the IQM and intervals over seeds per configuration and
eval set, the reduction against the constant device, the table and the training curves
(:mod:`prosthesis_agents.sweep`)."""

from __future__ import annotations

import json
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any, Optional

from . import config as cfgmod
from . import sweep_trials
from .episodes import format_number  # the numbers as evaluate's table writes them
from .stats import interval_estimate, poi_estimate
from .sweep_plan import DEFAULT_EVAL_SETS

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


def trial_values(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`SWEEP_METRICS` of one ``summarize`` result (episode means; None where absent), and
    ``episode_returns``, each episode's return in seed order (the probability of improvement's)."""
    out: dict[str, Any] = {}
    for key, _, where in SWEEP_METRICS:
        if where[0] == "return":
            out[key] = summary["return"]["mean"]
        elif where[0] == "failures":
            out[key] = summary["failures"]["rate"]
        else:
            found = next((summary["metrics"][k] for k in where[1:] if k in summary.get("metrics", {})), None)
            out[key] = found["mean"] if found else None
    out["episode_returns"] = [float(e["return"]) for e in summary.get("per_episode", [])] or None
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


def _poi(ok: Sequence[Mapping[str, Any]], name: str, ref: Optional[Mapping[str, Any]],
         reps: int) -> Optional[dict[str, Any]]:
    """P(a seed's return > the constant device's) on an episode of the eval set drawn at random
    (rliable's probability of improvement; tasks: the episodes, which every policy and the
    constant device run with the same seeds; runs: the training seeds).  None without the
    episodes' returns (a summary from before they were kept) or on a different episode count."""
    y = ((ref or {}).get("values") or {}).get("episode_returns")
    x = [((t["values"].get(name) or {}).get("episode_returns")) for t in ok]
    if not y or not x or any(not r or len(r) != len(y) for r in x):
        return None
    return poi_estimate(x, [y], reps=reps)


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
            "poi_vs_constant": {name: _poi(ok, name, _constant_row(controllers.get(name, []), label), reps)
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
            {**row, "values": trial_values(sweep_trials._evaluate_policy(
                row["env_id"], row["env_kwargs"], None, req["episodes"], req["eval_seed"],
                controller=row["controller"]))}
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
            poi = (c.get("poi_vs_constant") or {}).get(es["name"])
            if poi:
                parts.append(f"P(return > constant's) {poi['poi']:.2f} [{poi['ci_low']:.2f}, {poi['ci_high']:.2f}]")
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
