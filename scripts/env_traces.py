#!/usr/bin/env python
"""Hash the walking envs' traces, to show that a change keeps them bit for bit.

Each case steps an env (single or batched) under seeded random actions and hashes every
observation and reward (SHA-256, the first 16 hex digits).  Run it on two commits and compare:

    python scripts/env_traces.py > before.txt        # on the old commit (or PYTHONPATH=OLD_TREE)
    python scripts/env_traces.py > after.txt
    diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import hashlib
import sys

import numpy as np

import prosthesis_env  # noqa: F401  (registers the ids)


def single(env_id: str, steps: int, kwargs: dict, seed: int = 3) -> str:
    import gymnasium as gym

    env = gym.make(env_id, **kwargs)
    h = hashlib.sha256()
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    h.update(np.asarray(obs, np.float64).tobytes())
    for _ in range(steps):
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
        obs, r, term, trunc, _ = env.step(a)
        h.update(np.asarray(obs, np.float64).tobytes())
        h.update(np.float64(r).tobytes())
        if term or trunc:
            obs, _ = env.reset()
            h.update(b"R")
    env.close()
    return h.hexdigest()[:16]


def batched(env_id: str, steps: int, kwargs: dict, n: int = 3) -> str:
    import gymnasium as gym

    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    h = hashlib.sha256()
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(steps):
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
        obs, r, *_ = env.step(a)
        h.update(np.asarray(obs, np.float64).tobytes())
        h.update(np.asarray(r, np.float64).tobytes())
    env.close()
    return h.hexdigest()[:16]


RANDOM_PATIENT = {"randomize": {"mass_kg": [60.0, 90.0], "height_m": [1.72, 1.9]}}
CASES = {  # name: (function, env id, steps at scale 1, kwargs)
    "walk_v1": (single, "ProsthesisWalk-v1", 1200, {}),
    "walk_v0": (single, "ProsthesisWalk-v0", 800, {}),
    "walk_v1_random_patient": (single, "ProsthesisWalk-v1", 800, RANDOM_PATIENT),
    "knee": (single, "ProsthesisKnee-v0", 800, {"action_mode": "knee"}),
    "knee_pylon": (single, "ProsthesisKnee-v0", 800, {"action_mode": "knee_pylon"}),
    "batched_walk": (batched, "ProsthesisWalk-v1", 400, {}),
    "batched_knee": (batched, "ProsthesisKnee-v0", 400, {}),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cases", nargs="*", help=f"of {', '.join(CASES)} (default: all)")
    ap.add_argument("--scale", type=float, default=1.0, help="steps per case × this (default 1)")
    a = ap.parse_args(argv)
    unknown = sorted(set(a.cases) - set(CASES))
    if unknown:
        ap.error(f"unknown case(s): {', '.join(unknown)}")
    for name, (fn, env_id, steps, kwargs) in CASES.items():
        if not a.cases or name in a.cases:
            print(name, fn(env_id, max(1, round(steps * a.scale)), kwargs), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
