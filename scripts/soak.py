#!/usr/bin/env python
"""Soak every registered env of the package with random actions and count what goes wrong.

Runs ``--steps`` steps in all, split evenly over the newest version of every registered env
(``ProsthesisWalk-v1``, ``ProsthesisDrop-v0``, ...; an older version differs only in its gait file) ×
every action mode of its env × three action policies:

* ``uniform``: ``action_space.sample()`` every step;
* ``bangbang``: every entry at −1 or +1, switched after a random 1–20 steps;
* ``extremes``: each step a random pick of −1, +1, 0 and out-of-range values (±10, ±1e6), which
  the env must clip.

Each is made through ``gymnasium.make`` (its wrappers, the ``TimeLimit`` included) and reset on
every episode end.  The walk's patient is randomised at every reset over the whole ranges the
walker holds (mass, height, friction: ``prosthesis_env.model.biped``; docs/walking.md, "Patient
ranges") and its damper too (β range × 0.5–2, lag 0–50 ms); the drop draws its own drop height
and load.  Counted: steps, episodes, observations and rewards that are NaN/inf or outside the
observation space, exceptions (by type and message), physics errors (``info["physics_error"]``),
falls (walk) and over-compressions (drop), and steps per second.  Exit status 1 if anything but
falls and over-compressions was counted.  docs/robustness.md has the figures of

    python scripts/soak.py --steps 1000000 --json
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections import Counter

import numpy as np

POLICIES = ("uniform", "bangbang", "extremes")
_EXTREMES = np.array([-1.0, 1.0, 0.0, -10.0, 10.0, -1e6, 1e6])


def env_ids() -> list[str]:
    """The newest version of every env the package registers (not the ids others register on its
    entry points): an older version differs only in its data (ProsthesisWalk-v0: its gait file)."""
    import prosthesis_env

    newest: dict[str, str] = {}
    for env_id in prosthesis_env.ENV_IDS:
        name, version = env_id.rsplit("-v", 1)
        if name not in newest or int(version) > int(newest[name].rsplit("-v", 1)[1]):
            newest[name] = env_id
    return sorted(newest.values())


def action_modes(env_id: str) -> tuple[str, ...]:
    import gymnasium as gym

    module = importlib.import_module(gym.spec(env_id).entry_point.split(":")[0])
    return tuple(module.ACTION_MODES)


def env_kwargs(env_id: str, mode: str) -> dict:
    kwargs = {"action_mode": mode}
    if env_id.startswith(("ProsthesisWalk", "ProsthesisKnee")):
        from prosthesis_env.model.biped import FRICTION_RANGE, HEIGHT_RANGE_M, MASS_RANGE_KG

        kwargs["randomize"] = {"mass_kg": MASS_RANGE_KG, "height_m": HEIGHT_RANGE_M, "friction": FRICTION_RANGE,
                               "beta_scale": (0.5, 2.0), "tau_s": (0.0, 0.05)}
    return kwargs


class Policy:
    """Random actions of one kind, from its own generator."""

    def __init__(self, kind: str, space, rng: np.random.Generator):
        self.kind, self.shape, self.rng = kind, space.shape, rng
        self.space = space
        self._hold, self._sign = 0, np.ones(self.shape)

    def __call__(self) -> np.ndarray:
        if self.kind == "uniform":
            return self.rng.uniform(self.space.low, self.space.high).astype(np.float32)
        if self.kind == "bangbang":
            if self._hold <= 0:
                self._sign = self.rng.choice((-1.0, 1.0), size=self.shape)
                self._hold = int(self.rng.integers(1, 21))
            self._hold -= 1
            return self._sign.astype(np.float32)
        return self.rng.choice(_EXTREMES, size=self.shape).astype(np.float32)


def soak_one(env_id: str, mode: str, policy: str, steps: int, seed: int) -> dict:
    """Counts of ``steps`` steps of one env id × action mode × policy."""
    import gymnasium as gym

    env = gym.make(env_id, **env_kwargs(env_id, mode))
    act = Policy(policy, env.action_space, np.random.default_rng(seed))
    c = Counter()
    exceptions = Counter()
    space = env.observation_space
    t0, c0 = time.perf_counter(), time.process_time()
    need_reset = True
    episode = 0
    for _ in range(steps):
        try:
            if need_reset:
                obs, _ = env.reset(seed=seed + episode)
                episode += 1
                need_reset = False
                c["nonfinite_obs"] += int(not np.all(np.isfinite(obs)))
            obs, reward, term, trunc, info = env.step(act())
        except Exception as exc:  # noqa: BLE001 - counting every kind is the point
            exceptions[f"{type(exc).__name__}: {str(exc)[:120]}"] += 1
            need_reset = True
            continue
        c["steps"] += 1
        c["nonfinite_obs"] += int(not np.all(np.isfinite(obs)))
        c["obs_outside_space"] += int(not space.contains(obs))
        c["nonfinite_reward"] += int(not math.isfinite(float(reward)))
        c["physics_errors"] += int(info.get("physics_error") is not None)
        c["falls"] += int(bool(info.get("fell", False)))
        c["over_compressions"] += int(bool(info.get("over_compressed", False)))
        if term or trunc:
            c["episodes"] += 1
            need_reset = True
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    out = {"env_id": env_id, "action_mode": mode, "policy": policy, **{k: int(c[k]) for k in (
        "steps", "episodes", "nonfinite_obs", "nonfinite_reward", "obs_outside_space", "physics_errors",
        "falls", "over_compressions")}}
    out["exceptions"] = int(sum(exceptions.values()))
    out["exception_kinds"] = dict(exceptions)
    out["steps_per_s"] = c["steps"] / wall if wall > 0 else None
    # on a shared machine the process's CPU time is the fairer clock
    out["steps_per_cpu_s"] = c["steps"] / cpu if cpu > 0 else None
    return out


#: counts that must be zero: anything else is a finding
BAD_COUNTS = ("nonfinite_obs", "nonfinite_reward", "obs_outside_space", "physics_errors", "exceptions")


def soak(steps: int, seed: int = 0) -> dict:
    combos = [(i, m, p) for i in env_ids() for m in action_modes(i) for p in POLICIES]
    per = max(steps // len(combos), 1)
    t0, c0 = time.perf_counter(), time.process_time()
    runs = [soak_one(i, m, p, per, seed + 1000 * n) for n, (i, m, p) in enumerate(combos)]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    total = {k: sum(r[k] for r in runs) for k in ("steps", "episodes", *BAD_COUNTS[:-1], "exceptions",
                                                  "falls", "over_compressions")}
    total["wall_s"], total["cpu_s"] = wall, cpu
    total["steps_per_s"] = total["steps"] / wall if wall > 0 else None
    total["steps_per_cpu_s"] = total["steps"] / cpu if cpu > 0 else None
    return {"steps_requested": steps, "seed": seed, "total": total, "runs": runs,
            "ok": all(total[k] == 0 for k in BAD_COUNTS)}


def format_soak(res: dict) -> str:
    lines = [f"{'env id':<20} {'mode':<10} {'policy':<9} {'steps':>8} {'episodes':>8} {'NaN obs':>7} "
             f"{'NaN rew':>7} {'outside':>7} {'phys err':>8} {'exc':>5} {'falls':>6} {'overcomp':>8} "
             f"{'steps/s':>8} {'/cpu s':>8}"]
    for r in [*res["runs"], {"env_id": "total", "action_mode": "", "policy": "", **res["total"]}]:
        lines.append(f"{r['env_id']:<20} {r['action_mode']:<10} {r['policy']:<9} {r['steps']:>8} "
                     f"{r['episodes']:>8} {r['nonfinite_obs']:>7} {r['nonfinite_reward']:>7} "
                     f"{r['obs_outside_space']:>7} {r['physics_errors']:>8} {r['exceptions']:>5} "
                     f"{r['falls']:>6} {r['over_compressions']:>8} {r['steps_per_s'] or 0:>8.0f} "
                     f"{r['steps_per_cpu_s'] or 0:>8.0f}")
    for r in res["runs"]:
        for kind, n in r["exception_kinds"].items():
            lines.append(f"  {r['env_id']} {r['action_mode']} {r['policy']}: {n} x {kind}")
    lines.append("ok" if res["ok"] else "FINDINGS: see the non-zero NaN / outside / physics error / exception counts")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=30_000, help="steps in all, over every combination")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print strict JSON (null for undefined)")
    a = ap.parse_args(argv)
    if a.steps < 1 or a.seed < 0:
        ap.error("--steps must be >= 1 and --seed >= 0")
    res = soak(a.steps, a.seed)
    if a.json:
        from prosthesis_env import strict_json

        print(strict_json.dumps(res, indent=2))
    else:
        print(format_soak(res))
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
