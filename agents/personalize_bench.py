"""The personalisation benchmark, ``prosthesis personalize --benchmark`` (docs/personalize.md, "The
benchmark"): held-out patients × methods × tuner seeds, each a clinic visit of
:func:`prosthesis_agents.personalize.run_visit`.

* **Regret** of a visit after t trials: its best objective so far minus the patient's best, f*,
  as a fraction of the default fit's regret (f_default − f*): 1 at the default fit, 0 at the
  patient's best.  f* is the lowest objective any search found on the patient's trial walk: the
  reference search (CMA-ES for ``reference_trials`` trials, kept per patient in
  ``reference.json``) or a visit that went below it.
* **IQM regret curves** with 95 % stratified-bootstrap intervals, the patients the tasks and the
  seeds the runs (:mod:`prosthesis_agents.stats`, as the sweep reports them).
* **Trials to beat the default fit**: the first trial whose best so far is lower than the default
  fit's objective (every visit's first trial is the default fit itself), and the first ≥ 15 %
  lower; and the share of visits whose best setting is ≥ 15 % better than the default fit on the
  patient's held-out walk.
"""

from __future__ import annotations

import json
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prosthesis_env.errors import UsageError

from .personalize import METHODS, check_trials, make_tuner, run_visit
from .run_files import atomic_write_json
from .stats import iqm, stratified_bootstrap_ci

__all__ = ["benchmark", "reference", "load_reference", "print_summary", "plot_curves", "BEAT_MARGIN"]

#: "beats the default fit": an objective this fraction lower (the issue's target, 15 %)
BEAT_MARGIN = 0.15
#: the trials at which the summary reports the regret
REPORT_AT = (5, 10, 20)
#: the reference search's seed (one search per patient)
REFERENCE_SEED = 0


def _task_key(env_kwargs: Mapping[str, Any]) -> str:
    """What a reference depends on: the env's task (its parameters, trial length, gait) and the
    objective's weights; a cache entry of another task is not used."""
    from prosthesis_env.envs import tune_task

    key = {"params": list(env_kwargs["params"]), "trial_seconds": float(env_kwargs["trial_seconds"]),
           "gait": env_kwargs["gait"], "weights": tune_task.OBJECTIVE_WEIGHTS,
           "ranges": {n: [p.low, p.high, p.log] for n, p in tune_task.KNEE_PARAMS.items()}}
    return json.dumps(key, sort_keys=True)


def _read_cache(path) -> dict:
    p = pathlib.Path(path)
    if not p.is_file():
        return {}
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UsageError(f"reference cache {p}: unreadable ({exc}); delete it to search again") from None
    if not isinstance(data, dict):
        raise UsageError(f"reference cache {p}: expected a JSON object; delete it to search again")
    return data


def load_reference(path, patient_seed: int, env_kwargs: Mapping[str, Any]) -> Optional[dict]:
    """Patient ``patient_seed``'s cached reference of the task ``env_kwargs`` (a visit's
    ``env_kwargs``), or None."""
    return _read_cache(path).get(_task_key(env_kwargs), {}).get(str(patient_seed))


def reference(patient_seed: int, trials: int, env_kwargs: Mapping[str, Any], cache) -> dict:
    """Patient ``patient_seed``'s reference: the best of a CMA-ES search of ``trials`` trials (read
    from ``cache``, a JSON file, when it holds one of at least that many trials; else searched and
    written there).  {objective, setting, params, trials}."""
    from prosthesis_env.envs.tune_env import ProsthesisTuneEnv

    trials = check_trials(trials)
    env = ProsthesisTuneEnv(**{**dict(env_kwargs), "visit_trials": trials})
    env.reset(options={"patient_seed": patient_seed})
    task = {"params": list(env.space.names), "trial_seconds": env.trial_seconds, "gait": env.gait}
    data = _read_cache(cache)
    hit = data.get(_task_key(task), {}).get(str(patient_seed))
    if hit is not None and hit["trials"] >= trials:
        return hit
    tuner = make_tuner("cma", env.space.dim, seed=REFERENCE_SEED, x0=env.default_action())
    for _ in range(trials):
        x = tuner.ask()
        tuner.tell(x, env.step(x)[4]["objective"])
    x, f = tuner.best
    entry = {"objective": f, "setting": x.tolist(), "params": env.space.named(x), "trials": trials}
    data = _read_cache(cache)  # re-read: another patient's entry may have landed meanwhile
    data.setdefault(_task_key(task), {})[str(patient_seed)] = entry
    atomic_write_json(cache, data)
    return entry


def _first_below(curve: Sequence[float], level: float) -> Optional[int]:
    hits = [i + 1 for i, f in enumerate(curve) if f < level]
    return hits[0] if hits else None


def benchmark(out, patients: int = 20, seeds: int = 5, trials: int = 20,
              methods: Sequence[str] = ("random", "cma", "bo"), reference_trials: int = 500,
              env_kwargs: Optional[Mapping[str, Any]] = None, model=None,
              reference_cache=None, bootstrap_reps: int = 10_000, log=print) -> dict:
    """Run the benchmark into folder ``out`` (results.json, summary.md, regret.png; the reference
    cache ``reference_cache``, default ``out/reference.json``); the held-out patients are seeds
    0 … ``patients`` − 1.  Returns the results (what results.json holds)."""
    patients, seeds, trials = check_trials(patients), check_trials(seeds), check_trials(trials)
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise UsageError(f"methods: choose from {', '.join(METHODS)}, got {list(methods)}")
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache = pathlib.Path(reference_cache) if reference_cache else out / "reference.json"
    env_kwargs = dict(env_kwargs or {})
    visits: dict[str, list[list[dict]]] = {m: [] for m in methods}  # method -> patient -> seed
    refs = []
    for p in range(patients):
        ref = reference(p, reference_trials, env_kwargs, cache)
        refs.append(ref)
        for m in methods:
            visits[m].append([run_visit(m, p, trials, s, env_kwargs, model=model) for s in range(seeds)])
        default = visits[methods[0]][p][0]["default"]["objective"]
        log(f"patient {p}: default {default:.4f}, reference {ref['objective']:.4f}, "
            + ", ".join(f"{m} {np.mean([v['best']['objective'] for v in visits[m][p]]):.4f}" for m in methods))
    res = _summarise(visits, refs, trials, bootstrap_reps)
    res["setup"] = {"patients": patients, "seeds": seeds, "trials": trials, "methods": list(methods),
                    "reference_trials": reference_trials, "env_kwargs": visits[methods[0]][0][0]["env_kwargs"],
                    "reference_cache": str(cache)}
    atomic_write_json(out / "results.json", res)
    (out / "summary.md").write_text(summary_markdown(res), encoding="utf-8")
    plot_curves(res["curves"], out / "regret.png", ylabel="regret / default fit's regret (IQM, 95 % CI)",
                title=f"{patients} held-out patients x {seeds} seeds, {trials} trials")
    res["files"] = [str(out / n) for n in ("results.json", "summary.md", "regret.png")] + [str(cache)]
    return res


def _summarise(visits: dict, refs: list, trials: int, reps: int) -> dict:
    n_pat = len(refs)
    f_star = []
    for p in range(n_pat):
        lows = [v["best"]["objective"] for m in visits for v in visits[m][p]]
        f_star.append(min([refs[p]["objective"], *lows]))
    curves, table = {}, {}
    for m, per_patient in visits.items():
        # regret[s, p, t]: seed s (runs) × patient p (tasks), normalised by the default fit's regret
        reg = np.empty((len(per_patient[0]), n_pat, trials))
        beat, beat15, held = [], [], []
        for p, row in enumerate(per_patient):
            for s, v in enumerate(row):
                d = v["default"]["objective"]
                span = d - f_star[p]
                r = np.asarray(v["best_so_far"]) - f_star[p]
                reg[s, p] = r / span if span > 0 else np.zeros(trials)
                beat.append(_first_below(v["best_so_far"], d))
                beat15.append(_first_below(v["best_so_far"], (1.0 - BEAT_MARGIN) * d))
                h = v["heldout"]
                held.append(h["best_objective"] <= (1.0 - BEAT_MARGIN) * h["default_objective"])
        curve = {"iqm": [], "ci_low": [], "ci_high": [], "median": []}
        for t in range(trials):
            scores = reg[:, :, t]
            lo, hi = stratified_bootstrap_ci(scores, iqm, reps=reps, seed=t)
            curve["iqm"].append(float(iqm(scores)))
            curve["ci_low"].append(lo)
            curve["ci_high"].append(hi)
            curve["median"].append(float(np.median(scores)))
        curves[m] = curve
        at = {t: t for t in REPORT_AT if t <= trials}
        table[m] = {
            **{f"median_regret_at_{t}": curve["median"][t - 1] for t in at},
            **{f"iqm_regret_at_{t}": curve["iqm"][t - 1] for t in at},
            **{f"iqm_ci_at_{t}": [curve["ci_low"][t - 1], curve["ci_high"][t - 1]] for t in at},
            "median_trials_to_beat_default": _median_or_none(beat),
            "visits_beating_default": sum(b is not None for b in beat),
            "median_trials_to_beat_default_by_15pct": _median_or_none(beat15),
            "visits_beating_default_by_15pct": sum(b is not None for b in beat15),
            "heldout_share_beating_default_by_15pct": float(np.mean(held)),
            "visits": len(beat),
        }
    first = next(iter(visits))
    per_patient = [{"patient": visits[first][p][0]["patient"], "f_star": f_star[p], "reference": refs[p],
                    "default": visits[first][p][0]["default"]["objective"]} for p in range(n_pat)]
    return {"curves": curves, "table": table, "patients": per_patient,
            "visits": {m: [[_slim(v) for v in row] for row in per] for m, per in visits.items()}}


def _median_or_none(values):
    got = [v for v in values if v is not None]
    return float(np.median(got)) if got else None


def _slim(v: dict) -> dict:
    return {k: v[k] for k in ("seed", "patient", "best", "default", "heldout", "best_so_far")}


def summary_markdown(res: dict) -> str:
    s, t = res["setup"], res["table"]
    ats = [a for a in REPORT_AT if a <= s["trials"]]
    head = ("| method | " + " | ".join(f"median / IQM regret at {a}" for a in ats)
            + " | trials to beat the default (median; visits) | held-out: visits ≥ 15 % better than the default |")
    lines = [f"{s['patients']} held-out patients × {s['seeds']} seeds × {s['trials']} trials of "
             f"{s['env_kwargs']['trial_seconds']:g} s; reference: CMA-ES, {s['reference_trials']} trials per patient. "
             "Regret as a fraction of the default fit's (1 = the default fit, 0 = the patient's best).", "",
             head, "|" + "---|" * (3 + len(ats))]
    for m, r in t.items():
        cells = [f"{r[f'median_regret_at_{a}']:.3f} / {r[f'iqm_regret_at_{a}']:.3f} "
                 f"[{r[f'iqm_ci_at_{a}'][0]:.3f}, {r[f'iqm_ci_at_{a}'][1]:.3f}]" for a in ats]
        mt = r["median_trials_to_beat_default"]
        lines.append(f"| {m} | " + " | ".join(cells)
                     + f" | {'–' if mt is None else f'{mt:g}'}; {r['visits_beating_default']}/{r['visits']}"
                     + f" | {100 * r['heldout_share_beating_default_by_15pct']:.0f} % |")
    return "\n".join(lines) + "\n"


def print_summary(res: dict) -> None:
    print(summary_markdown(res))
    print("files: " + ", ".join(res.get("files", [])))


def plot_curves(curves: Mapping[str, Mapping[str, Sequence[float]]], path, ylabel: str, title: str = "") -> None:
    """Regret against trials, one line per method (``iqm``; a band where ``ci_low``/``ci_high`` are
    given), written atomically to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from prosthesis_env.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for m, c in curves.items():
        y = np.asarray(c["iqm"], dtype=float)
        x = np.arange(1, len(y) + 1)
        (line,) = ax.plot(x, y, marker=".", label=m)
        if "ci_low" in c:
            ax.fill_between(x, c["ci_low"], c["ci_high"], color=line.get_color(), alpha=0.2)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trials")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
