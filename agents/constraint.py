"""Gait symmetry as a constraint, not a weight: PPO-Lagrangian on the walking envs' step SIs.

The walking envs pay ``asymmetry_weight · |SI_length|`` and ``asymmetry_time_weight · |SI_time|`` at
each heel strike (the SIs over the last ``asymmetry_steps`` steps of each side:
``prosthesis_env.envs.walk_env``, "Rewards").  A fixed weight trades symmetry for the stump's
relief at one exchange rate, the same for every patient and every stage of learning.  Here the two
weights are the Lagrange multipliers λ_L, λ_T of the constraints

    E|SI_length| ≤ d_L,   E|SI_time| ≤ d_T

(expectations over the heel strikes of the training rollouts), and after every rollout each takes a
projected dual-ascent step (Ray, Achiam & Amodei 2019, "Benchmarking safe exploration", PPO-Lagrangian;
Stooke, Achiam & Abbeel 2020 on its oscillation):

    λ ← clip(λ + multiplier_lr · (Ĵ − d), 0, max_multiplier)

with Ĵ the rollout's mean |SI| at the heel strikes.  The reward PPO sees is the Lagrangian's:
the env's own terms with the multipliers as the asymmetry weights.  The bound d is ``bound_length``
/ ``bound_time`` or, left null, the sized constant device's mean |SI| on the run's evaluation
episodes (the same patients and seeds the run is evaluated on) plus ``margin`` (1 point).

Every rollout's (step, Ĵ, d, λ) is a row of ``constraint.json`` in the run folder (atomic; a resume
takes its multipliers from the last row at or before its start), logged to TensorBoard under
``constraint/`` and drawn in ``constraint.png``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from .config import RunConfig, RunPaths, atomic_save, atomic_write_json, read_json

#: the run folder's files of the constraint
CONSTRAINT_JSON = "constraint.json"
CONSTRAINT_PNG = "constraint.png"
_SIDES = (("length", "step_length_si"), ("time", "step_time_si"))


def _number(x: Any) -> Optional[float]:
    """A finite float of an info value, else None (the SIs are None, or NaN under NumericInfo,
    until both sides have stepped)."""
    if x is None or isinstance(x, (bool, np.bool_)):
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def heel_strike_sis(info: dict) -> Optional[tuple[Optional[float], Optional[float]]]:
    """(|SI_length|, |SI_time|) of a step's ``info`` if it holds a heel strike, else None."""
    hs = info.get("heel_strike")
    if hs is None or (isinstance(hs, float) and math.isnan(hs)):
        return None
    out = []
    for _, key in _SIDES:
        v = _number(info.get(key))
        out.append(None if v is None else abs(v))
    return out[0], out[1]


def collect_heel_strike_sis(seen: dict[str, list[float]], info: dict) -> None:
    """Append a step's |SI|s to ``seen["length"]`` / ``seen["time"]`` if its ``info`` holds a heel
    strike (the training rollouts' and the constant device's reference, measured alike)."""
    sis = heel_strike_sis(info)
    if sis is not None:
        for (side, _), v in zip(_SIDES, sis):
            if v is not None:
                seen[side].append(v)


def check_constraint_env(cfg: RunConfig) -> None:
    """A ConfigError unless ``cfg.env_id`` has the walking envs' asymmetry term to constrain."""
    from prosthesis_env.config import ConfigError

    from .config import make_env

    env = make_env(cfg.env_id, cfg.env_kwargs)
    try:
        if not hasattr(env.unwrapped, "set_asymmetry_weights"):
            raise ConfigError(f"constraint.enabled: {cfg.env_id} has no step-symmetry term to constrain "
                              "(the walking envs ProsthesisWalk and ProsthesisKnee have)")
    finally:
        env.close()


def constant_device_sis(cfg: RunConfig, make_env, episodes: int, seed: int) -> dict[str, float]:
    """Mean |SI_length| and |SI_time| at the heel strikes of the sized constant device on ``episodes``
    episodes (seeds ``seed + i``), the bound's reference."""
    from .baselines import make_baseline
    from .episodes import run_episodes

    env = make_env()
    seen: dict[str, list[float]] = {"length": [], "time": []}
    try:
        run_episodes(env, make_baseline("constant", env), episodes, seed,
                     on_info=lambda info: collect_heel_strike_sis(seen, info))
    finally:
        env.close()
    return {side: float(np.mean(v)) if v else 0.0 for side, v in seen.items()}


@dataclass
class Multipliers:
    """The two multipliers and their bounds, and ``record``: constraint.json's content (the rows up to
    the run's start), which :class:`SymmetryConstraint` extends."""

    length: float
    time: float
    bound_length: float
    bound_time: float
    record: dict


def initial_multipliers(cfg: RunConfig, paths: RunPaths, make_env, eval_seed: int, start: int) -> Multipliers:
    """The bounds (given, or the constant device's |SI| + margin, cached in constraint.json) and the
    multipliers: a resume's last row at or before ``start``, else ``initial_multiplier`` (null: the
    env's ``asymmetry_weight`` and ``asymmetry_time_weight``)."""
    c = cfg.constraint
    saved = read_json(paths.root / CONSTRAINT_JSON)
    saved = saved if isinstance(saved, dict) else {}
    key = {"env_id": cfg.env_id, "env_kwargs": cfg.to_dict()["env_kwargs"], "episodes": cfg.eval_episodes,
           "seed": eval_seed}
    ref = saved.get("constant_device") if saved.get("key") == key else None
    if (c.bound_length is None or c.bound_time is None) and not (
            isinstance(ref, dict) and all(isinstance(ref.get(s), (int, float)) for s, _ in _SIDES)):
        ref = constant_device_sis(cfg, make_env, cfg.eval_episodes, eval_seed)
    ref = ref if isinstance(ref, dict) else {}
    bl = c.bound_length if c.bound_length is not None else ref["length"] + c.margin
    bt = c.bound_time if c.bound_time is not None else ref["time"] + c.margin
    kw = cfg.env_kwargs
    w_length = float(kw.get("asymmetry_weight", 5.0))  # 5: the walking envs' default
    w_time = float(kw["asymmetry_time_weight"]) if kw.get("asymmetry_time_weight") is not None else w_length
    if c.initial_multiplier is not None:
        w_length = w_time = c.initial_multiplier
    rows = [r for r in saved.get("rows", []) if isinstance(r, dict) and isinstance(r.get("timesteps"), int)
            and r["timesteps"] <= start] if start > 0 else []
    if rows and all(isinstance(rows[-1].get(f"lambda_{s}"), (int, float)) for s, _ in _SIDES):
        w_length, w_time = float(rows[-1]["lambda_length"]), float(rows[-1]["lambda_time"])
    record = {"key": key, "constant_device": ref or None, "bound_length": bl, "bound_time": bt, "rows": rows}
    atomic_write_json(paths.root / CONSTRAINT_JSON, record)
    return Multipliers(w_length, w_time, bl, bt, record)


class SymmetryConstraint(BaseCallback):
    """The multipliers' dual ascent after each rollout, applied to the training envs."""

    def __init__(self, cfg: RunConfig, paths: RunPaths, multipliers: Multipliers):
        super().__init__(verbose=0)
        self.cfg = cfg.constraint
        self.paths = paths
        self.m = multipliers
        self.record = multipliers.record
        self._sis: dict[str, list[float]] = {"length": [], "time": []}

    def _apply(self) -> None:
        self.training_env.env_method("set_asymmetry_weights", self.m.length, self.m.time)

    def _on_training_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            collect_heel_strike_sis(self._sis, info)
        return True

    def _on_rollout_end(self) -> None:
        c = self.cfg
        row: dict[str, Any] = {"timesteps": int(self.model.num_timesteps)}
        for side, _ in _SIDES:
            seen = self._sis[side]
            j = float(np.mean(seen)) if seen else None
            bound = getattr(self.m, f"bound_{side}")
            lam = getattr(self.m, side)
            if j is not None:
                lam = float(np.clip(lam + c.multiplier_lr * (j - bound), 0.0, c.max_multiplier))
                setattr(self.m, side, lam)
            row.update({f"si_{side}": j, f"bound_{side}": bound, f"lambda_{side}": lam,
                        f"heel_strikes_{side}": len(seen)})
            self.logger.record(f"constraint/lambda_{side}", lam)
            if j is not None:
                self.logger.record(f"constraint/abs_si_{side}", j)
            self._sis[side] = []
        self._apply()
        self.record["rows"].append(row)
        atomic_write_json(self.paths.root / CONSTRAINT_JSON, self.record)

    def _on_training_end(self) -> None:
        plot_constraint(self.paths, self.record.get("rows", []))


def plot_constraint(paths: RunPaths, rows: list[dict[str, Any]]) -> None:
    """``constraint.png``: each |SI| against its bound, and the multipliers, over env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not rows:
        return
    x = [r["timesteps"] for r in rows]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, constrained_layout=True)
    for side, colour in (("length", "C0"), ("time", "C1")):
        y = [np.nan if r.get(f"si_{side}") is None else 100.0 * r[f"si_{side}"] for r in rows]
        a1.plot(x, y, "o-", ms=3, color=colour, label=f"|step-{side} SI| (rollout mean)")
        a1.plot(x, [100.0 * r[f"bound_{side}"] for r in rows], "--", color=colour, label=f"bound ({side})")
        a2.plot(x, [r[f"lambda_{side}"] for r in rows], "o-", ms=3, color=colour, label=f"λ ({side})")
    a1.set_ylabel("|SI| (%)")
    a2.set_ylabel("multiplier")
    a2.set_xlabel("env steps")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize="small")
    atomic_save(paths.root / CONSTRAINT_PNG, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)
